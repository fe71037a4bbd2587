//! Forward kinematics against the reference check values, and the IK contract: every usable
//! candidate really reaches the target inside the limits, out-of-reach targets are never pulled
//! back, and the choice prefers the steepest approach, then the smallest motion.

use nalgebra::Vector3;
use proptest::prelude::*;
use std::path::Path;
use visarm::config::Config;
use visarm::kinematics::{Arm, ElbowBranch};

fn arm() -> Arm {
    Arm::from_config(&Config::load(Path::new("config/visarm.toml")).unwrap())
}

fn close(a: Vector3<f64>, b: [f64; 3], tol: f64) -> bool {
    (a - Vector3::from(b)).norm() < tol
}

#[test]
fn fk_matches_the_reference_check_values() {
    let arm = arm();
    let zero = arm.chain.tool(&[0.0; 5]);
    assert!(
        close(zero.position_mm, [-25.0, 0.0, 467.0], 0.01),
        "{:?}",
        zero.position_mm
    );
    assert!(close(zero.approach, [0.0, 0.0, 1.0], 1e-9));
    let survey = arm.chain.tool(&[-6.0, 29.0, 77.0, 90.0, -10.0]);
    assert!(
        close(survey.position_mm, [134.72, -14.16, 166.73], 0.01),
        "{:?}",
        survey.position_mm
    );
    assert!(
        close(survey.approach, [0.665, -0.070, -0.743], 0.001),
        "{:?}",
        survey.approach
    );
}

#[test]
fn frames_end_at_the_tool_point() {
    let arm = arm();
    let q = [-6.0, 29.0, 77.0, 90.0, -10.0];
    let frames = arm.chain.frames(&q);
    // Frame 4's origin at the survey pose: where the camera bracket sits.
    assert!(
        close(frames[3].translation.vector, [32.0, -3.0, 282.0], 1.5),
        "{:?}",
        frames[3].translation
    );
    assert_eq!(frames[4].translation.vector, arm.chain.tool(&q).position_mm);
}

#[test]
fn a_target_out_of_reach_is_unreachable_not_pulled_back() {
    let arm = arm();
    let s = arm.solve([600.0, 0.0, 50.0], None, None);
    assert_eq!(s.chosen, None);
    assert!(
        s.candidates
            .iter()
            .all(|c| c.joints_deg.is_none() && c.rejected.is_some())
    );
    let fixed = arm.solve([600.0, 0.0, 50.0], Some(90.0), None);
    assert_eq!(fixed.chosen, None);
    assert_eq!(fixed.candidates.len(), 4, "one candidate per branch");
}

#[test]
fn the_reach_limits_of_the_reference_hold() {
    // Steepest approach at z = 50 mm: about 88 deg at 190 mm, 76 at 250, 57 at 310, 40 at 350.
    let arm = arm();
    for (r, steepest) in [(190.0, 88.0), (250.0, 76.0), (310.0, 57.0), (350.0, 40.0)] {
        let s = arm.solve([r, 0.0, 50.0], None, None);
        let chosen = s.chosen_candidate().expect("reachable");
        assert!(
            (chosen.pitch_deg - steepest).abs() < 1.5,
            "r {r}: {} vs {steepest}",
            chosen.pitch_deg
        );
    }
}

#[test]
fn a_vertical_approach_is_chosen_when_feasible() {
    let s = arm().solve([150.0, 40.0, 50.0], None, None);
    assert_eq!(s.chosen_candidate().unwrap().pitch_deg, 90.0);
}

#[test]
fn the_smallest_motion_breaks_ties_between_branches() {
    let arm = arm();
    let target = [300.0, 0.0, 150.0];
    let s = arm.solve(target, Some(40.0), None);
    let usable: Vec<_> = s.candidates.iter().filter(|c| c.is_usable()).collect();
    let up = usable
        .iter()
        .find(|c| c.branch.elbow == ElbowBranch::Up)
        .expect("elbow up usable");
    let down = usable
        .iter()
        .find(|c| c.branch.elbow == ElbowBranch::Down)
        .expect("elbow down usable");
    for (from, want) in [(up, ElbowBranch::Up), (down, ElbowBranch::Down)] {
        let again = arm.solve(target, Some(40.0), from.joints_deg.as_ref());
        assert_eq!(again.chosen_candidate().unwrap().branch.elbow, want);
    }
}

#[test]
fn limit_rejections_name_the_joint() {
    // Straight behind the base: the front branch needs the base at 180 deg.
    let s = arm().solve([-200.0, 0.0, 50.0], Some(90.0), None);
    let front = s
        .candidates
        .iter()
        .find(|c| c.joints_deg.is_some_and(|q| q[0].abs() > 170.0))
        .unwrap();
    let reason = front.rejected.as_ref().unwrap().to_string();
    assert!(
        reason.starts_with("base 180.0 deg outside its limits -80..90"),
        "{reason}"
    );
    assert!(!front.within_limits);
}

fn limits_strategy() -> impl Strategy<Value = [f64; 4]> {
    // Within the shipped soft limits of q1..q4.
    (
        -80.0..90.0f64,
        -80.0..80.0f64,
        -90.0..90.0f64,
        -90.0..90.0f64,
    )
        .prop_map(|(a, b, c, d)| [a, b, c, d])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn ik_at_the_pitch_of_a_reachable_pose_reaches_it(q in limits_strategy()) {
        let arm = arm();
        let q5 = arm.ik.wrist_roll_deg;
        let pose = arm.chain.tool(&[q[0], q[1], q[2], q[3], q5]);
        let p = pose.position_mm;
        let radial = Vector3::new(p.x, p.y, 0.0);
        prop_assume!(radial.norm() > 20.0);
        let pitch = (-pose.approach.z).atan2(pose.approach.dot(&radial.normalize())).to_degrees();
        let s = arm.solve([p.x, p.y, p.z], Some(pitch), None);
        let chosen = s.chosen_candidate().expect("the pose itself is a solution");
        let qc = chosen.joints_deg.unwrap();
        let reached = arm.chain.tool(&qc);
        prop_assert!((reached.position_mm - p).norm() < 0.1);
        prop_assert!((reached.approach - pose.approach).norm() < 1e-6);
        prop_assert!(arm.limit_violation(&qc).is_none());
        for c in s.candidates.iter().filter(|c| c.is_usable()) {
            let r = arm.chain.tool(&c.joints_deg.unwrap()).position_mm;
            prop_assert!((r - p).norm() < 0.1);
        }
    }

    #[test]
    fn the_sweep_picks_the_steepest_usable_approach(q in limits_strategy()) {
        let arm = arm();
        let pose = arm.chain.tool(&[q[0], q[1], q[2], q[3], arm.ik.wrist_roll_deg]);
        let p = pose.position_mm;
        prop_assume!(p.x.hypot(p.y) > 20.0);
        let s = arm.solve([p.x, p.y, p.z], None, None);
        let Some(chosen) = s.chosen_candidate() else {
            // Only when the pose's own pitch lies outside the swept range.
            let pitch = (-pose.approach.z).atan2(pose.approach.dot(&Vector3::new(p.x, p.y, 0.0).normalize())).to_degrees();
            prop_assert!(pitch < arm.ik.pitch_min_deg || pitch > arm.ik.pitch_max_deg, "pitch {pitch} unreachable");
            return Ok(());
        };
        let qc = chosen.joints_deg.unwrap();
        prop_assert!((arm.chain.tool(&qc).position_mm - p).norm() < 0.1);
        prop_assert!(arm.limit_violation(&qc).is_none());
        let steep = |pitch: f64| (pitch - 90.0).abs();
        for c in s.candidates.iter().filter(|c| c.is_usable()) {
            prop_assert!(steep(chosen.pitch_deg) <= steep(c.pitch_deg) + 1e-9);
        }
    }
}
