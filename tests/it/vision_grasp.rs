//! The grasp check on simulated survey frames: a held cube is seen as held and empty jaws as
//! empty, in dim and bright light, with the measured numbers in the reading.

use crate::support::*;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::render::{RenderOptions, Renderer};
use visarm::sim::world::{GraspOutcome, World};
use visarm::vision::grasp::{GraspReading, check_grasp};

/// The survey frame with a `color` cube held (grasped straight down, then carried) or lying on
/// the board with the jaws empty.
fn reading(color: &str, holding: bool, light: f64, seed: u64) -> GraspReading {
    let config = config();
    let sim = sim(&config);
    let renderer = Renderer::new(&config).unwrap();
    let mut options = RenderOptions::from_config(&sim.render);
    options.light_level = light;
    let q = config.poses.survey_deg;
    let mut world = World::empty(&config, &sim);
    let paint = match color {
        "red" => [4.0, 214.0, 206.0],
        "green" => [65.0, 200.0, 200.0],
        _ => [112.0, 210.0, 200.0],
    };
    let cube = world.place_cube(color, paint, 250.0, 20.0, 0.0);
    if holding {
        let c = world.cubes[cube].pose.translation.vector;
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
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
    let mut physics = ArmPhysics::new(
        ArmModel::from_config(&config, &sim),
        servo_command_deg(&config, &q, config.gripper.open_deg),
        seed,
    );
    let state = physics.settle(servo_command_deg(&config, &q, grip), holding);
    world.carry(&state.tool_pose(&renderer.chain));
    let frame = renderer.render(&world, &state, &options, seed);
    check_grasp(&frame.to_mat().unwrap(), &config.vision.grasp).unwrap()
}

#[test]
fn a_held_cube_is_seen_in_dim_and_bright_light() {
    for (color, light) in [("red", 0.6), ("blue", 1.0), ("green", 1.4), ("blue", 0.6)] {
        let r = reading(color, true, light, 4);
        assert!(r.held, "{color} at light {light}: {r:?}");
        assert!(r.area_px >= 1500.0 && r.bottom_fraction > 0.5, "{r:?}");
    }
}

#[test]
fn empty_jaws_are_seen_as_empty_in_dim_and_bright_light() {
    for light in [0.6, 1.0, 1.4] {
        let r = reading("red", false, light, 5);
        assert!(!r.held, "light {light}: {r:?}");
        assert!(r.reason.is_some());
        assert!(r.area_px < 1500.0, "{r:?}");
    }
}
