//! The simulator backend end to end: the servo driver talks to it as to the original firmware,
//! a SET moves the true arm over the modelled time, a grasped cube rides with the jaws, opening
//! over its bin scores it, and the camera renders from wherever the arm truly is.

use nalgebra::{Point3, Vector3};
use std::path::Path;
use visarm::config::{Config, JointBiasDeg};
use visarm::joint::ArmJointsDeg;
use visarm::kinematics::Arm;
use visarm::servo::{BusError, BusSettings, Gate, ServoBus, Target};
use visarm::sim::backend::{RigEvent, SimOptions, SimRig, Truth};
use visarm::sim::firmware::{Fault, Faults};
use visarm::sim::render::Renderer;
use visarm::sim::world::{CubePlace, DropOutcome, table_pose};

fn config() -> Config {
    Config::load(Path::new("config/visarm.toml")).unwrap()
}

fn rig(config: &Config, edit: impl FnOnce(&mut SimOptions)) -> (ServoBus<SimRig>, Truth) {
    let mut options = SimOptions::from_sim(config.sim.as_ref().unwrap());
    edit(&mut options);
    let rig = SimRig::new(config, &options).unwrap();
    let truth = rig.truth();
    let bus = ServoBus::open(rig, BusSettings::from_config(config)).unwrap();
    (bus, truth)
}

fn move_to(bus: &mut ServoBus<SimRig>, config: &Config, q: ArmJointsDeg, gripper_deg: f64) {
    let target = Target {
        joints_deg: q,
        gripper_deg: Some(gripper_deg),
    };
    let plan = Gate::from_config(config)
        .plan(&target, bus.pose().as_ref())
        .unwrap();
    let report = bus.move_to(&plan).unwrap();
    assert!(report.completed);
}

#[test]
fn a_set_moves_the_true_arm_over_the_modelled_time() {
    let config = config();
    let (mut bus, truth) = rig(&config, |_| {});
    let before = bus.transport().modelled_ms();
    let q = [20.0, 10.0, 30.0, 40.0, -10.0];
    let target = Target {
        joints_deg: q,
        gripper_deg: Some(config.gripper.open_deg),
    };
    let plan = Gate::from_config(&config)
        .plan(&target, bus.pose().as_ref())
        .unwrap();
    bus.move_to(&plan).unwrap();
    let scene = truth.scene();
    // The simulated clock ran for at least the firmware's modelled motion.
    assert!(
        scene.time_ms - before >= plan.total_ms(),
        "{} < {}",
        scene.time_ms - before,
        plan.total_ms()
    );
    assert_eq!(scene.time_ms, bus.transport().modelled_ms());
    // The true arm is where it was sent, up to the error model (sag, backlash, noise).
    let sim = config.sim.as_ref().unwrap();
    let slack = sim.arm.backlash_deg + sim.arm.deadband_deg + 4.0 * sim.arm.joint_noise_deg + 0.01;
    for i in [0, 2, 3, 4] {
        assert!(
            (scene.arm.joints_deg[i] - q[i]).abs() <= slack,
            "q{}: {:?}",
            i + 1,
            scene.arm.joints_deg
        );
    }
    let sag = scene.arm.shoulder_sag_deg;
    assert!(
        (scene.arm.joints_deg[1] - sag - q[1]).abs() <= slack,
        "{:?}",
        scene.arm
    );
}

#[test]
fn the_true_arm_follows_the_bias_not_the_command() {
    let config = config();
    let bias = JointBiasDeg {
        base: 6.0,
        ..JointBiasDeg::default()
    };
    let (mut bus, truth) = rig(&config, |o| o.bias = Some(bias));
    let survey = config.poses.survey_deg;
    move_to(&mut bus, &config, survey, config.gripper.open_deg);
    let biased = truth.scene();
    assert!(
        (biased.arm.joints_deg[0] - (survey[0] - 6.0)).abs() < 0.5,
        "{:?}",
        biased.arm
    );

    // The camera renders from the true pose: the same scene unbiased looks different.
    let (mut plain_bus, plain_truth) = rig(&config, |_| {});
    move_to(&mut plain_bus, &config, survey, config.gripper.open_deg);
    let renderer = Renderer::new(&config).unwrap();
    let options = config.sim.as_ref().unwrap().render.clone();
    let a = bus.transport().snapshot(&renderer, &options, 7);
    let b = plain_bus.transport().snapshot(&renderer, &options, 7);
    let differing = a
        .bgr
        .iter()
        .zip(&b.bgr)
        .filter(|(x, y)| x.abs_diff(**y) > 40)
        .count();
    assert!(
        differing > a.bgr.len() / 50,
        "only {differing} bytes differ"
    );
    assert_eq!(
        plain_truth.scene().world,
        biased.world,
        "same seed, same scene"
    );
}

/// The tool point that puts the jaw pads on `centre` for an approach at `pitch_deg`, and the IK
/// solution for it: the steepest pitch that works.
fn grasp_solution(
    config: &Config,
    arm: &Arm,
    centre: Vector3<f64>,
) -> (ArmJointsDeg, Vector3<f64>) {
    let pad_mm = config.sim.as_ref().unwrap().gripper.pad_depth_mm;
    let radial = Vector3::new(centre.x, centre.y, 0.0).normalize();
    for pitch in (0..=90).rev().map(f64::from) {
        let p = pitch.to_radians();
        let approach = radial * p.cos() - Vector3::z() * p.sin();
        let tool = centre - approach * pad_mm;
        if let Some(c) = arm.solve(tool.into(), Some(pitch), None).chosen_candidate() {
            return (c.joints_deg.unwrap(), approach);
        }
    }
    panic!("no grasp for {centre:?}");
}

#[test]
fn pick_carry_and_drop_into_the_right_bin() {
    let config = config();
    let arm = Arm::from_config(&config);
    let (mut bus, truth) = rig(&config, |_| {});
    let half = config.sim.as_ref().unwrap().cube_size_mm / 2.0;
    let centre = Vector3::new(235.0, 30.0, half);
    let (pick_q, approach) = grasp_solution(&config, &arm, centre);
    // Square the cube to the jaws (the wrist roll is fixed): its faces align with the jaw axes.
    let jaws_x = arm.chain.frames(&pick_q)[4] * Vector3::x();
    let yaw_deg = jaws_x.y.atan2(jaws_x.x).to_degrees();
    let color = truth.scene().world.cubes[0].color.clone();
    truth.edit_world(|w| {
        w.cubes.truncate(1);
        w.cubes[0].pose = table_pose(centre.x, centre.y, half, yaw_deg);
    });

    // Above the cube, open; straight down along the approach; close.
    let above = arm.solve((centre - approach * 100.0).into(), None, Some(&pick_q));
    let above_q = above.chosen_candidate().unwrap().joints_deg.unwrap();
    move_to(&mut bus, &config, above_q, config.gripper.open_deg);
    move_to(&mut bus, &config, pick_q, config.gripper.open_deg);
    move_to(&mut bus, &config, pick_q, config.gripper.hold_deg);
    let events = truth.events_since(0).0;
    assert!(
        matches!(events.last(), Some(RigEvent::GripperStalled { .. })),
        "closing on a cube stalls the gripper: {events:?}"
    );
    assert!(
        events
            .iter()
            .any(|e| matches!(e, RigEvent::Grasped { cube: 0, color: c, .. } if *c == color)),
        "{events:?}"
    );

    // Lift: the cube rides with the jaws.
    move_to(&mut bus, &config, above_q, config.gripper.hold_deg);
    let lifted = truth.scene();
    assert_eq!(lifted.world.cubes[0].place, CubePlace::Held);
    let cube_z = lifted.world.cubes[0].pose.translation.z;
    assert!(cube_z > half + 40.0, "the cube stayed down: z {cube_z}");
    let jaws = lifted.arm.tool_pose(&arm.chain) * Point3::new(0.0, 0.0, 35.0);
    assert!((lifted.world.cubes[0].pose.translation.vector - jaws.coords).norm() < 20.0);

    // Over its bin, open: it drops in and scores.
    let bin = Vector3::from(config.bins[&color]);
    let over_bin = arm.solve(bin.into(), None, Some(&above_q));
    let bin_q = over_bin
        .chosen_candidate()
        .expect("bin reachable")
        .joints_deg
        .unwrap();
    move_to(&mut bus, &config, bin_q, config.gripper.hold_deg);
    move_to(&mut bus, &config, bin_q, config.gripper.open_deg);
    let done = truth.scene();
    assert!(
        truth.events_since(0).0.iter().any(|e| matches!(
            e,
            RigEvent::Released {
                outcome: DropOutcome::InBin { correct: true, .. },
                ..
            }
        )),
        "{:?}",
        truth.events_since(0).0
    );
    assert_eq!(done.world.score().correct, 1);
    assert_eq!(done.world.held(), None);
}

#[test]
fn closing_beside_a_cube_misses_and_nothing_is_carried() {
    let config = config();
    let arm = Arm::from_config(&config);
    let (mut bus, truth) = rig(&config, |_| {});
    let half = config.sim.as_ref().unwrap().cube_size_mm / 2.0;
    let centre = Vector3::new(235.0, 30.0, half);
    let (pick_q, _) = grasp_solution(&config, &arm, centre);
    // The cube lies 40 mm to the side of where the jaws close.
    truth.edit_world(|w| {
        w.cubes.truncate(1);
        w.cubes[0].pose = table_pose(centre.x, centre.y + 40.0, half, 0.0);
    });
    move_to(&mut bus, &config, pick_q, config.gripper.open_deg);
    move_to(&mut bus, &config, pick_q, config.gripper.closed_deg);
    assert!(
        truth
            .events_since(0)
            .0
            .iter()
            .any(|e| matches!(e, RigEvent::Missed { .. })),
        "{:?}",
        truth.events_since(0).0
    );
    assert_eq!(truth.scene().world.held(), None);
}

#[test]
fn a_firmware_fault_reaches_the_driver_through_the_backend() {
    let config = config();
    let (mut bus, _) = rig(&config, |o| {
        o.faults = Faults::none().with(Fault::ResetDuringSet)
    });
    let target = Target {
        joints_deg: [20.0, 0.0, 0.0, 0.0, -10.0],
        gripper_deg: None,
    };
    let plan = Gate::from_config(&config)
        .plan(&target, bus.pose().as_ref())
        .unwrap();
    assert!(matches!(bus.move_to(&plan), Err(BusError::Reset(_))));
}

#[test]
fn the_arm_command_drives_the_built_in_simulator_without_a_port() {
    let visarm = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_visarm"))
            .args(args)
            .output()
            .unwrap()
    };
    let out = visarm(&[
        "arm",
        "set",
        "--joints",
        "-6,29,77,90,-10",
        "--gripper",
        "open",
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["completed"], serde_json::Value::Bool(true));
    assert_eq!(
        v["sent"].as_array().unwrap().last().unwrap(),
        "SET -6 29 77 90 -10 0"
    );
    let refused = visarm(&["arm", "set", "--joints", "0,85,0,0,0"]);
    assert_eq!(refused.status.code(), Some(4));
}

#[test]
fn a_paced_rig_moves_in_wall_time_while_its_camera_streams() {
    let config = config();
    let (bus, truth) = rig(&config, |o| o.time_scale = Some(0.2));
    let renderer = std::sync::Arc::new(Renderer::new(&config).unwrap());
    let options = config.sim.as_ref().unwrap().render.clone();
    let mut camera = bus.transport().camera(renderer, options, 5).unwrap();
    let thread_config = config.clone();
    let mover = std::thread::spawn(move || {
        let mut bus = bus;
        move_to(&mut bus, &thread_config, [30.0, 0.0, 0.0, 0.0, -10.0], 0.0);
    });
    // Watch the true base angle from this thread while the bus thread moves the arm.
    let mut seen = Vec::new();
    while !mover.is_finished() {
        let base = truth.scene().arm.joints_deg[0];
        if seen.last().is_none_or(|&b: &f64| (b - base).abs() > 0.5) {
            seen.push(base);
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    mover.join().unwrap();
    assert!(
        seen.iter().any(|&b| b > 3.0 && b < 27.0),
        "no intermediate angle seen: {seen:?}"
    );
    let frame =
        visarm::camera::FrameSource::next_frame(&mut camera, std::time::Duration::from_secs(60))
            .unwrap();
    assert_eq!((frame.width_px, frame.height_px), (1280, 720));
    assert!(frame.timestamp_ms > 0 && frame.timestamp_ms <= truth.scene().time_ms);
}
