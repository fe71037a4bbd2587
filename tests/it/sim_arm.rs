//! The arm's error model: bias against offset, shoulder sag, backlash, deadband, slew, noise.

use crate::support::*;
use visarm::config::{Config, Sim};
use visarm::joint::Joint;
use visarm::kinematics::Arm;
use visarm::sim::arm_model::{ArmModel, ArmPhysics, TrueArmState, servo_command_deg};

/// An ideal arm except for what a test switches on.
fn quiet(sim: &Sim) -> Sim {
    let mut s = sim.clone();
    s.arm.shoulder_compliance_deg_per_kg_m = 0.0;
    s.arm.backlash_deg = 0.0;
    s.arm.deadband_deg = 0.0;
    s.arm.joint_noise_deg = 0.0;
    s
}

fn run(config: &Config, sim: &Sim, q: &[f64; 5], seed: u64) -> TrueArmState {
    let servo = servo_command_deg(config, q, config.gripper.open_deg);
    let mut arm = ArmPhysics::new(ArmModel::from_config(config, sim), [0.0; 6], seed);
    arm.settle(servo, false)
}

#[test]
fn true_angle_is_servo_minus_bias_and_an_equal_offset_compensates_exactly() {
    let mut config = config();
    let mut sim = quiet(&sim(&config));
    let bias = [6.0, -2.0, 3.0, -4.0, 1.0];
    sim.arm.bias_deg.base = bias[0];
    sim.arm.bias_deg.shoulder = bias[1];
    sim.arm.bias_deg.elbow = bias[2];
    sim.arm.bias_deg.wrist_pitch = bias[3];
    sim.arm.bias_deg.wrist_roll = bias[4];
    let q = config.poses.survey_deg;
    // Offsets 0: the arm is off by exactly the bias.
    let off = run(&config, &sim, &q, 1);
    for i in 0..5 {
        assert_eq!(off.joints_deg[i], q[i] - bias[i], "joint {i}");
    }
    // Offsets = bias: the true joints are the commanded ones.
    for (i, joint) in Joint::ARM.into_iter().enumerate() {
        config.joints.get_mut(joint).offset_deg = bias[i];
    }
    let fixed = run(&config, &sim, &q, 1);
    assert_eq!(fixed.joints_deg, q);
}

#[test]
fn with_the_full_error_model_offset_equal_to_bias_is_the_same_as_no_bias() {
    let config0 = config();
    let sim0 = sim(&config0);
    let mut config = config0.clone();
    let mut sim = sim0.clone();
    sim.arm.bias_deg.base = 6.0;
    sim.arm.bias_deg.shoulder = -2.0;
    config.joints.base.offset_deg = 6.0;
    config.joints.shoulder.offset_deg = -2.0;
    let q = [10.0, 20.0, 60.0, 70.0, -10.0];
    let a = run(&config0, &sim0, &q, 9);
    let b = run(&config, &sim, &q, 9);
    for i in 0..5 {
        assert!(
            (a.joints_deg[i] - b.joints_deg[i]).abs() < 1e-9,
            "joint {i}: {a:?} vs {b:?}"
        );
    }
    // But the truth is not the model: sag and noise remain.
    assert!((0..5).any(|i| (a.joints_deg[i] - q[i]).abs() > 1e-3));
}

#[test]
fn the_shoulder_sags_more_with_load_and_with_reach_and_lowers_the_tool() {
    let config = config();
    let mut sim = quiet(&sim(&config));
    sim.arm.shoulder_compliance_deg_per_kg_m = 40.0;
    let model = ArmModel::from_config(&config, &sim);
    let survey = config.poses.survey_deg;
    let empty = model.shoulder_sag_deg(&survey, false);
    let loaded = model.shoulder_sag_deg(&survey, true);
    assert!(
        empty.abs() > 0.1 && loaded.abs() > empty.abs(),
        "{empty} {loaded}"
    );
    // A held cube's share grows with reach: near the base against the board's far edge.
    let arm = Arm::from_config(&config);
    let pick = |x: f64| {
        arm.solve([x, 0.0, 80.0], None, None)
            .chosen_candidate()
            .unwrap()
            .joints_deg
            .unwrap()
    };
    let cube_share =
        |q: &[f64; 5]| (model.shoulder_sag_deg(q, true) - model.shoulder_sag_deg(q, false)).abs();
    assert!(cube_share(&pick(320.0)) > 1.5 * cube_share(&pick(190.0)));
    // Sag turns the shoulder whichever way drops the payload (at the survey pose a smaller q2).
    let chain = arm.chain.clone();
    let mut sagged = survey;
    sagged[1] += loaded;
    assert!(chain.tool(&sagged).position_mm.z < chain.tool(&survey).position_mm.z - 1.0);
    let state = run(&config, &sim, &survey, 1);
    assert!((state.shoulder_sag_deg - empty).abs() < 1e-9);
    assert!((state.joints_deg[1] - (survey[1] + empty)).abs() < 1e-9);
}

#[test]
fn backlash_makes_the_result_depend_on_the_approach_direction() {
    let config = config();
    let mut sim = quiet(&sim(&config));
    sim.arm.backlash_deg = 1.0;
    let model = ArmModel::from_config(&config, &sim);
    let target = servo_command_deg(&config, &[0.0, 20.0, 0.0, 0.0, 0.0], 0.0);
    let below = servo_command_deg(&config, &[0.0, 10.0, 0.0, 0.0, 0.0], 0.0);
    let above = servo_command_deg(&config, &[0.0, 30.0, 0.0, 0.0, 0.0], 0.0);
    let from_below = ArmPhysics::new(model.clone(), below, 1).settle(target, false);
    let from_above = ArmPhysics::new(model, above, 1).settle(target, false);
    assert!(
        (from_below.joints_deg[1] - 19.5).abs() < 1e-9,
        "{:?}",
        from_below.joints_deg
    );
    assert!(
        (from_above.joints_deg[1] - 20.5).abs() < 1e-9,
        "{:?}",
        from_above.joints_deg
    );
}

#[test]
fn a_servo_ignores_commands_inside_its_deadband() {
    let config = config();
    let mut sim = quiet(&sim(&config));
    sim.arm.deadband_deg = 1.5;
    let mut arm = ArmPhysics::new(ArmModel::from_config(&config, &sim), [0.0; 6], 1);
    let mut servo = [0.0; 6];
    let ch = usize::from(config.joints.elbow.channel);
    servo[ch] = 1.0;
    assert_eq!(arm.settle(servo, false).joints_deg[2], 0.0);
    servo[ch] = 2.0;
    assert_eq!(arm.settle(servo, false).joints_deg[2], 2.0);
}

#[test]
fn servos_slew_at_their_speed() {
    let config = config();
    let sim = quiet(&sim(&config));
    let mut arm = ArmPhysics::new(ArmModel::from_config(&config, &sim), [0.0; 6], 1);
    let mut servo = [0.0; 6];
    servo[usize::from(config.joints.base.channel)] = 60.0;
    let s = arm.step(servo, 100.0, false);
    let expected = sim.arm.servo_speed_deg_per_s * 0.1;
    assert!(
        (s.joints_deg[0] - expected).abs() < 1e-9,
        "{}",
        s.joints_deg[0]
    );
    assert!((arm.step(servo, 1000.0, false).joints_deg[0] - 60.0).abs() < 1e-9);
}

#[test]
fn joint_noise_has_the_configured_spread_and_is_seeded() {
    let config = config();
    let mut sim = quiet(&sim(&config));
    sim.arm.joint_noise_deg = 0.2;
    let servo = servo_command_deg(&config, &config.poses.survey_deg, 0.0);
    let samples = |seed| {
        let mut arm = ArmPhysics::new(ArmModel::from_config(&config, &sim), servo, seed);
        (0..2000)
            .map(|_| arm.step(servo, 10.0, false).joints_deg[0])
            .collect::<Vec<_>>()
    };
    let a = samples(4);
    assert_eq!(a, samples(4));
    assert_ne!(a, samples(5));
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    let sd = (a.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
    assert!(
        (mean - config.poses.survey_deg[0]).abs() < 0.02 && (sd - 0.2).abs() < 0.02,
        "{mean} {sd}"
    );
}
