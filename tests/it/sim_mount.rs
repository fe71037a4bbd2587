//! The camera mount in the shipped config: from the survey pose the whole board is in view with
//! a margin, and the jaws (and a held cube) project into the grasp check's ROI at the bottom
//! centre, below the board.

use crate::support::*;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use visarm::kinematics::Arm;
use visarm::sim::render::Renderer;
use visarm::sim::world::World;

const MARGIN_PX: f64 = 40.0;

#[test]
fn the_whole_board_is_in_view_from_the_survey_pose() {
    let config = config();
    let sim = sim(&config);
    let world = World::empty(&config, &sim);
    let renderer = Renderer::new(&config).unwrap();
    // The console's model (no sag, no bias): where the camera should be.
    let cam = renderer.camera_pose(&config.poses.survey_deg);
    let (w, h) = (
        f64::from(config.camera.width_px),
        f64::from(config.camera.height_px),
    );
    let (x0, x1, y0, y1) = world.board.outer_extent_mm();
    let m = sim.render.paper_margin_mm;
    let sheet = [
        (x0 - m, y0 - m),
        (x1 + m, y0 - m),
        (x1 + m, y1 + m),
        (x0 - m, y1 + m),
    ]
    .map(|(x, y)| world.board.to_robot * Point3::new(x, y, 0.0));
    for p in world.board.outer_corners_robot().iter().chain(sheet.iter()) {
        let [u, v] = renderer.project(&cam, p).expect("in front of the camera");
        assert!(
            (MARGIN_PX..w - MARGIN_PX).contains(&u) && (MARGIN_PX..h - MARGIN_PX).contains(&v),
            "board corner {p} projects to ({u:.0}, {v:.0})"
        );
    }
    // And the camera looks at the board's centre.
    let [u, v] = renderer.project(&cam, &world.board.centre_robot()).unwrap();
    assert!(
        (u - config.camera.cx_px).abs() < 5.0 && (v - config.camera.cy_px).abs() < 5.0,
        "({u}, {v})"
    );
}

#[test]
fn the_jaws_and_a_held_cube_project_into_the_grasp_check_roi_below_the_board() {
    let config = config();
    let sim = sim(&config);
    let world = World::empty(&config, &sim);
    let renderer = Renderer::new(&config).unwrap();
    let q = config.poses.survey_deg;
    let cam = renderer.camera_pose(&q);
    let tool = Arm::from_config(&config).chain.frames(&q)[4];
    let (w, h) = (
        f64::from(config.camera.width_px),
        f64::from(config.camera.height_px),
    );
    let in_roi =
        |[u, v]: [f64; 2]| (0.30 * w..=0.70 * w).contains(&u) && (0.65 * h..=h).contains(&v);
    let g = &sim.gripper;
    // Both finger tips (their far corners), open, and the pads' centre where a cube is held.
    let mut points = vec![g_point(&tool, 0.0, 0.0, g.pad_depth_mm)];
    for side in [-1.0, 1.0] {
        for along in [-1.0, 1.0] {
            let across = side * (g.open_gap_mm / 2.0 + g.finger_thickness_mm);
            points.push(g_point(
                &tool,
                along * g.finger_width_mm / 2.0,
                across,
                g.finger_length_mm,
            ));
        }
    }
    // The near edge of the board's squares in the image (the jaws may cover the paper margin).
    let (x0, x1, _, y1) = world.board.outer_extent_mm();
    let edge: Vec<[f64; 2]> = (0..=100)
        .map(|i| x0 + (x1 - x0) * f64::from(i) / 100.0)
        .map(|x| {
            renderer
                .project(&cam, &(world.board.to_robot * Point3::new(x, y1, 0.0)))
                .unwrap()
        })
        .collect();
    for p in &points {
        let px = renderer.project(&cam, p).unwrap();
        assert!(
            in_roi(px),
            "jaw point {p} projects to {px:?}, outside the ROI"
        );
        let near = edge
            .iter()
            .min_by(|a, b| (a[0] - px[0]).abs().total_cmp(&(b[0] - px[0]).abs()))
            .unwrap();
        assert!(
            px[1] > near[1],
            "jaw point at {px:?} overlaps the board (edge at {near:?})"
        );
    }
    // Centred: the held cube's centre is near the middle column.
    let [u, _] = renderer.project(&cam, &points[0]).unwrap();
    assert!((u - w / 2.0).abs() < 0.05 * w, "held cube at column {u:.0}");
}

fn g_point(tool: &Isometry3<f64>, x: f64, y: f64, z: f64) -> Point3<f64> {
    (tool * Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity()))
        * Point3::origin()
}

/// What the grasp check relies on: at the survey pose a held cube is a large saturated blob in
/// the ROI, centred, reaching the ROI's lower part; with empty jaws there is none.
#[test]
fn a_held_cube_fills_the_grasp_check_roi_and_empty_jaws_do_not() {
    use nalgebra::Vector3;
    use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};

    use visarm::sim::world::GraspOutcome;

    let config = config();
    let sim = sim(&config);
    let renderer = Renderer::new(&config).unwrap();
    let options = sim.render.clone();
    let q = config.poses.survey_deg;
    let saturated_blob = |holding: bool| {
        let mut world = World::empty(&config, &sim);
        let cube = world.place_cube("red", [4.0, 214.0, 206.0], 250.0, 20.0, 0.0);
        let mut physics = ArmPhysics::new(
            ArmModel::from_config(&config, &sim),
            servo_command_deg(&config, &q, config.gripper.open_deg),
            2,
        );
        if holding {
            // Grasp it with a straight-down approach, then carry it to the survey pose.
            let c = world.cubes[cube].pose.translation.vector;
            let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
                Vector3::new(0.0, 1.0, 0.0),
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.0, 0.0, -1.0),
            ]));
            let tool = Isometry3::from_parts(
                Translation3::from(c + Vector3::z() * sim.gripper.pad_depth_mm),
                UnitQuaternion::from_rotation_matrix(&r),
            );
            assert!(matches!(
                world.close_gripper(&tool),
                GraspOutcome::Grasped { .. }
            ));
        }
        let grip = if holding {
            config.gripper.hold_deg
        } else {
            config.gripper.open_deg
        };
        let state = physics.settle(servo_command_deg(&config, &q, grip), holding);
        world.carry(&state.tool_pose(&renderer.chain));
        let frame = renderer.render(&world, &state, &options, 3);
        // As the grasp check does: saturation, median-blurred over 7 x 7.
        let mut channels = opencv::core::Vector::<opencv::core::Mat>::new();
        opencv::core::split(&hsv(&frame), &mut channels).unwrap();
        let mut sat = opencv::core::Mat::default();
        opencv::imgproc::median_blur(&channels.get(1).unwrap(), &mut sat, 7).unwrap();
        let (w, h) = (frame.width_px as i32, frame.height_px as i32);
        let (u0, u1, v0) = (
            (0.30 * w as f64) as i32,
            (0.70 * w as f64) as i32,
            (0.65 * h as f64) as i32,
        );
        let (mut n, mut lo_u, mut hi_u, mut hi_v) = (0, i32::MAX, 0, 0);
        for v in v0..h {
            for u in u0..u1 {
                if *opencv::prelude::MatTraitConst::at_2d::<u8>(&sat, v, u).unwrap() >= 70 {
                    n += 1;
                    lo_u = lo_u.min(u);
                    hi_u = hi_u.max(u);
                    hi_v = hi_v.max(v);
                }
            }
        }
        (n, lo_u, hi_u, hi_v, w, h, v0)
    };
    let (n, lo_u, hi_u, hi_v, w, h, v0) = saturated_blob(true);
    assert!(n >= 1500, "held cube covers {n} px of the ROI");
    assert!(
        hi_v > v0 + (h - v0) / 2,
        "reaches the lower half of the ROI: {hi_v}"
    );
    let centre = f64::from(lo_u + hi_u) / 2.0;
    assert!(
        (centre - f64::from(w) / 2.0).abs() < 0.08 * f64::from(w),
        "centred: {centre}"
    );
    let (empty, ..) = saturated_blob(false);
    assert!(
        empty < 100,
        "empty jaws and table are not saturated: {empty} px"
    );
}
