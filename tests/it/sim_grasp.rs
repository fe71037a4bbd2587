//! Grasp physics: tolerances across, along and in height, yaw mod 90, pushes, carrying,
//! dropping into bins, the stalled gripper servo, and an end-to-end pick through the IK.

use crate::support::*;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use visarm::config::{Config, Sim};
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::grasp::MissReason;
use visarm::sim::world::{CubePlace, DropOutcome, GraspOutcome, World};

const PAINT: [f64; 3] = [112.0, 210.0, 200.0];

/// A tool pose (frame 5) for a straight-down approach with the jaws' closing direction at
/// `jaw_yaw_deg` about robot z, placing the pads' centre at `pads`.
fn tool_down(sim: &Sim, pads: Vector3<f64>, jaw_yaw_deg: f64) -> Isometry3<f64> {
    let (s, c) = jaw_yaw_deg.to_radians().sin_cos();
    let y = Vector3::new(c, s, 0.0);
    let z = Vector3::new(0.0, 0.0, -1.0);
    let x = y.cross(&z);
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        Matrix3::from_columns(&[x, y, z]),
    ));
    let tool_point = pads - z * sim.gripper.pad_depth_mm;
    Isometry3::from_parts(Translation3::from(tool_point), r)
}

fn setup(cube_yaw_deg: f64) -> (Config, Sim, World, usize) {
    let config = config();
    let sim = sim(&config);
    let mut world = World::empty(&config, &sim);
    let cube = world.place_cube("blue", PAINT, 250.0, 20.0, cube_yaw_deg);
    (config, sim, world, cube)
}

fn centre(world: &World, cube: usize) -> Vector3<f64> {
    world.cubes[cube].pose.translation.vector
}

#[test]
fn centred_jaws_grasp() {
    let (_, sim, mut world, cube) = setup(0.0);
    let out = world.close_gripper(&tool_down(&sim, centre(&world, cube), 0.0));
    assert!(
        matches!(out, GraspOutcome::Grasped { cube: c, .. } if c == cube),
        "{out:?}"
    );
    assert_eq!(world.cubes[cube].place, CubePlace::Held);
    assert_eq!(world.held(), Some(cube));
}

#[test]
fn small_offsets_within_tolerance_still_grasp() {
    let (_, sim, mut world, cube) = setup(0.0);
    let t = &sim.gripper;
    let off = Vector3::new(
        0.8 * t.along_tol_mm,
        0.8 * t.across_tol_mm,
        0.8 * t.height_tol_mm,
    );
    // Jaw yaw 0: the jaws close along robot x (across) and their faces run along robot y.
    let out = world.close_gripper(&tool_down(
        &sim,
        centre(&world, cube) + Vector3::new(off.y, -off.x, -off.z),
        0.0,
    ));
    assert!(matches!(out, GraspOutcome::Grasped { .. }), "{out:?}");
}

#[test]
fn off_across_the_jaws_misses_and_pushes_the_cube() {
    let (_, sim, mut world, cube) = setup(0.0);
    let before = centre(&world, cube);
    let across = sim.gripper.across_tol_mm + 3.0;
    // Jaws closing along robot x, centred 12 mm in -x of the cube: the cube sits at +across.
    let out = world.close_gripper(&tool_down(
        &sim,
        before - Vector3::new(across, 0.0, 0.0),
        0.0,
    ));
    match out {
        GraspOutcome::Missed {
            reason: MissReason::Across(o),
            pushed_mm: Some(push),
            ..
        } => {
            assert!((o.across_mm - across).abs() < 1e-9);
            assert!((push.norm() - sim.gripper.miss_push_mm).abs() < 1e-9);
            assert!(push.x > 0.0, "shoved away from the jaw centre: {push}");
        }
        other => panic!("{other:?}"),
    }
    let moved = centre(&world, cube) - before;
    assert!((moved.norm() - sim.gripper.miss_push_mm).abs() < 1e-9);
    assert_eq!(world.cubes[cube].place, CubePlace::Table);
    assert_eq!(world.held(), None);
}

#[test]
fn off_along_the_jaws_misses() {
    let (_, sim, mut world, cube) = setup(0.0);
    let along = sim.gripper.along_tol_mm + 3.0;
    let out = world.close_gripper(&tool_down(
        &sim,
        centre(&world, cube) + Vector3::new(0.0, along, 0.0),
        0.0,
    ));
    assert!(
        matches!(
            out,
            GraspOutcome::Missed {
                reason: MissReason::Along(_),
                ..
            }
        ),
        "{out:?}"
    );
    assert_eq!(world.held(), None);
}

#[test]
fn too_high_misses() {
    let (_, sim, mut world, cube) = setup(0.0);
    let up = sim.gripper.height_tol_mm + 5.0;
    let out = world.close_gripper(&tool_down(
        &sim,
        centre(&world, cube) + Vector3::new(0.0, 0.0, up),
        0.0,
    ));
    match out {
        GraspOutcome::Missed {
            reason: MissReason::Height(o),
            ..
        } => assert!(
            (o.height_mm - up).abs() < 1e-9,
            "cube lies beyond the pads: {o:?}"
        ),
        other => panic!("{other:?}"),
    }
    // Far above, the jaws close on air and the cube is untouched.
    let before = centre(&world, cube);
    let out = world.close_gripper(&tool_down(&sim, before + Vector3::new(0.0, 0.0, 80.0), 0.0));
    assert!(
        matches!(
            out,
            GraspOutcome::Missed {
                cube: None,
                reason: MissReason::NoCube,
                pushed_mm: None
            }
        ),
        "{out:?}"
    );
    assert_eq!(centre(&world, cube), before);
}

#[test]
fn yaw_counts_modulo_ninety_degrees() {
    for (cube_yaw, jaw_yaw, grasps) in [
        (0.0, 0.0, true),
        (90.0, 0.0, true),
        (45.0, 0.0, false),
        (-90.0, 10.0, true),
        (30.0, 30.0, true),
        // A fixed wrist roll against a rotated cube: the paper's main failure.
        (30.0, 0.0, false),
    ] {
        let (_, sim, mut world, cube) = setup(cube_yaw);
        let out = world.close_gripper(&tool_down(&sim, centre(&world, cube), jaw_yaw));
        match (grasps, &out) {
            (true, GraspOutcome::Grasped { .. }) => {}
            (
                false,
                GraspOutcome::Missed {
                    reason: MissReason::Yaw(o),
                    ..
                },
            ) => {
                assert!(o.yaw_deg.abs() > sim.gripper.yaw_tol_deg, "{o:?}")
            }
            _ => panic!("cube {cube_yaw} deg, jaws {jaw_yaw} deg: {out:?}"),
        }
    }
}

#[test]
fn a_held_cube_follows_the_gripper() {
    let (_, sim, mut world, cube) = setup(0.0);
    let start = centre(&world, cube);
    assert!(matches!(
        world.close_gripper(&tool_down(&sim, start, 0.0)),
        GraspOutcome::Grasped { .. }
    ));
    let moved_to = start + Vector3::new(-40.0, 60.0, 120.0);
    let tool = tool_down(&sim, moved_to, 25.0);
    world.carry(&tool);
    assert!((centre(&world, cube) - moved_to).norm() < 1e-9);
    // It turns with the jaws too.
    assert!(
        (world.cubes[cube].yaw_deg() - 25.0).abs() < 1e-6
            || (world.cubes[cube].yaw_deg() - 25.0).abs() % 90.0 < 1e-6
    );
    // A second close while holding changes nothing.
    assert!(
        matches!(world.close_gripper(&tool), GraspOutcome::AlreadyHolding { cube: c } if c == cube)
    );
}

fn carry_and_open_at(color: &str, drop_xy: (f64, f64)) -> (World, Option<DropOutcome>) {
    let config = config();
    let sim = sim(&config);
    let mut world = World::empty(&config, &sim);
    let cube = world.place_cube(color, PAINT, 250.0, 20.0, 0.0);
    let start = centre(&world, cube);
    assert!(matches!(
        world.close_gripper(&tool_down(&sim, start, 0.0)),
        GraspOutcome::Grasped { .. }
    ));
    let over = Vector3::new(drop_xy.0, drop_xy.1, 120.0);
    let out = world.open_gripper(&tool_down(&sim, over, 0.0));
    (world, out)
}

#[test]
fn opening_over_the_right_bin_scores_correct() {
    let config = config();
    let b = config.bins["blue"];
    let (world, out) = carry_and_open_at("blue", (b[0] + 20.0, b[1] - 20.0));
    assert_eq!(
        out,
        Some(DropOutcome::InBin {
            cube: 0,
            bin: "blue".into(),
            correct: true
        })
    );
    assert_eq!(world.score().correct, 1);
    assert_eq!(world.score().wrong, 0);
    assert_eq!(world.held(), None);
}

#[test]
fn opening_over_another_bin_scores_wrong() {
    let config = config();
    let b = config.bins["yellow"];
    let (world, out) = carry_and_open_at("blue", (b[0], b[1]));
    assert_eq!(
        out,
        Some(DropOutcome::InBin {
            cube: 0,
            bin: "yellow".into(),
            correct: false
        })
    );
    assert_eq!((world.score().correct, world.score().wrong), (0, 1));
}

#[test]
fn opening_elsewhere_drops_the_cube_onto_the_table_below() {
    let (world, out) = carry_and_open_at("blue", (200.0, -40.0));
    match out {
        Some(DropOutcome::OnTable { cube, position_mm }) => {
            assert!(
                (position_mm - Vector3::new(200.0, -40.0, world.cube_size_mm / 2.0)).norm() < 1e-9
            );
            assert_eq!(world.cubes[cube].place, CubePlace::Table);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(world.score(), Default::default());
}

#[test]
fn opening_with_nothing_held_drops_nothing() {
    let (_, sim, mut world, cube) = setup(0.0);
    assert_eq!(
        world.open_gripper(&tool_down(&sim, centre(&world, cube), 0.0)),
        None
    );
}

#[test]
fn the_gripper_servo_stalls_when_closed_on_a_cube() {
    let config = config();
    let sim = sim(&config);
    let q = config.poses.survey_deg;
    let open = servo_command_deg(&config, &q, config.gripper.open_deg);
    let closed = servo_command_deg(&config, &q, config.gripper.closed_deg);
    let mut arm = ArmPhysics::new(ArmModel::from_config(&config, &sim), open, 1);
    let empty = arm.settle(closed, false);
    assert!(!empty.gripper_stalled);
    assert!(
        empty.jaw_gap_mm < 1.0,
        "closed on nothing: {}",
        empty.jaw_gap_mm
    );
    let mut arm = ArmPhysics::new(ArmModel::from_config(&config, &sim), open, 1);
    let holding = arm.settle(closed, true);
    assert!(holding.gripper_stalled);
    assert!((holding.jaw_gap_mm - sim.cube_size_mm).abs() < 1e-9);
    let released = arm.settle(open, true);
    assert!(!released.gripper_stalled);
}

/// Through the kinematics: the IK's pick pose grasps at the true pose; a base bias the config
/// does not know about makes it miss, and an offset equal to the bias fixes it.
#[test]
fn a_bias_makes_the_ik_pick_miss_and_the_matching_offset_fixes_it() {
    let mut config = config();
    let mut sim = sim(&config);
    sim.arm.bias_deg.base = 6.0;
    // Near the base a nearly vertical approach is possible (the far board needs tilted ones).
    let target = [185.0, 20.0, config.motion.pick_z_mm];
    let arm = visarm::kinematics::Arm::from_config(&config);
    let q = arm
        .solve(target, Some(85.0), None)
        .chosen_candidate()
        .unwrap()
        .joints_deg
        .unwrap();
    let tool = arm.chain.frames(&q)[4];
    // The model's pads centre, where the cube sits.
    let pads = tool * nalgebra::Point3::new(0.0, 0.0, sim.gripper.pad_depth_mm);
    assert!(
        (pads.z - sim.cube_size_mm / 2.0).abs() < 2.0,
        "pick height puts the pads at the cube centre: {pads}"
    );
    let jaws_y = tool.rotation * Vector3::y();
    let jaw_yaw = jaws_y.y.atan2(jaws_y.x).to_degrees();
    let pick = |config: &Config| {
        let mut world = World::empty(config, &sim);
        world.place_cube("green", PAINT, pads.x, pads.y, jaw_yaw);
        let open = servo_command_deg(config, &q, config.gripper.open_deg);
        let mut physics = ArmPhysics::new(ArmModel::from_config(config, &sim), open, 3);
        let state = physics.settle(open, false);
        world.close_gripper(&state.tool_pose(&arm.chain))
    };
    let out = pick(&config);
    assert!(
        matches!(out, GraspOutcome::Missed { .. }),
        "6 deg of base bias should miss: {out:?}"
    );
    config.joints.base.offset_deg = 6.0;
    let out = pick(&config);
    assert!(
        matches!(out, GraspOutcome::Grasped { .. }),
        "offset = bias should grasp: {out:?}"
    );
}
