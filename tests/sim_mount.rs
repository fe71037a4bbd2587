//! The camera mount in the shipped config: from the survey pose the whole board is in view with
//! a margin, and the jaws (and a held cube) project into the grasp check's ROI at the bottom
//! centre, below the board.

mod common;

use common::*;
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
    let renderer = Renderer::new(&config);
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
    let renderer = Renderer::new(&config);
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
