//! The IK on the edges of its geometry, where rounding decides: targets at full stretch and fully
//! folded (both elbow signs coincide), the wrist centre on the base axis, pitches at the ends of
//! the sweep, and poses with a joint exactly on its soft limit. None may panic, and each must
//! still find the pose it came from.

use nalgebra::Vector3;
use proptest::prelude::*;
use std::path::Path;
use visarm::config::Config;
use visarm::joint::{ArmJointsDeg, Joint};
use visarm::kinematics::{Arm, ElbowBranch, IkCandidate, Rejection, wrap_deg};

fn arm() -> Arm {
    Arm::from_config(&Config::load(Path::new("config/visarm.toml")).unwrap())
}

/// The approach pitch of a pose below horizontal, measured outwards from the base axis (the
/// IK's convention); `None` when the tool point is too near the axis to say what is outward.
fn pitch_of(arm: &Arm, q: &ArmJointsDeg) -> Option<f64> {
    let pose = arm.chain.tool(q);
    let p = pose.position_mm;
    let radial = Vector3::new(p.x, p.y, 0.0);
    (radial.norm() > 20.0).then(|| {
        (-pose.approach.z)
            .atan2(pose.approach.dot(&radial.normalize()))
            .to_degrees()
    })
}

fn target_of(arm: &Arm, q: &ArmJointsDeg) -> [f64; 3] {
    arm.chain.tool(q).position_mm.into()
}

fn reaches(arm: &Arm, c: &IkCandidate, target: [f64; 3], tol_mm: f64) -> bool {
    c.joints_deg
        .is_some_and(|q| (arm.chain.tool(&q).position_mm - Vector3::from(target)).norm() < tol_mm)
}

/// Both elbow candidates of one base branch, when both have joint angles.
fn elbow_pairs(cands: &[IkCandidate]) -> Vec<(ArmJointsDeg, ArmJointsDeg)> {
    cands
        .iter()
        .filter(|c| c.branch.elbow == ElbowBranch::Up)
        .filter_map(|up| {
            let down = cands.iter().find(|d| {
                d.branch.base == up.branch.base
                    && d.branch.elbow == ElbowBranch::Down
                    && d.pitch_deg == up.pitch_deg
            })?;
            Some((up.joints_deg?, down.joints_deg?))
        })
        .collect()
}

/// The largest joint difference, deg, modulo a turn (folded, -180 and 180 are one angle).
fn max_diff(a: &ArmJointsDeg, b: &ArmJointsDeg) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| wrap_deg(x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_reported_full_stretch_target_gives_candidates_not_a_panic() {
    // Issue 10: `visarm ik --target 197.8,0,70.6 [--pitch 90]` hit `unreachable!`.
    let arm = arm();
    let target = [197.8, 0.0, 70.6];
    let swept = arm.solve(target, None, None);
    let chosen = swept
        .chosen_candidate()
        .expect("reachable at a tilted pitch");
    assert!(reaches(&arm, chosen, target, 0.5));

    let fixed = arm.solve(target, Some(90.0), None);
    assert_eq!(fixed.candidates.len(), 4);
    let pairs = elbow_pairs(&fixed.candidates);
    assert_eq!(pairs.len(), 1, "the front branch is at full stretch");
    for (up, down) in pairs {
        assert!(max_diff(&up, &down) < 1e-6, "{up:?} vs {down:?}");
    }
    // Straight down it needs the wrist pitch beyond its limit: refused, named.
    assert!(fixed.chosen.is_none());
    assert!(fixed.candidates.iter().any(|c| matches!(
        c.rejected,
        Some(Rejection::JointLimit {
            joint: Joint::WristPitch,
            ..
        })
    )));
}

#[test]
fn the_sweep_ends_on_its_maximum_whatever_the_step() {
    let mut arm = arm();
    for step in [0.1, 0.7, 1.0, 7.0, 30.0] {
        arm.ik.pitch_step_deg = step;
        let pitches: Vec<f64> = arm.swept_pitches().collect();
        assert_eq!(pitches.first(), Some(&arm.ik.pitch_min_deg), "step {step}");
        assert_eq!(pitches.last(), Some(&arm.ik.pitch_max_deg), "step {step}");
        assert!(
            pitches
                .windows(2)
                .all(|w| w[1] > w[0] && w[1] - w[0] <= step + 1e-9),
            "step {step}: {pitches:?}"
        );
    }
}

fn arm_angles() -> impl Strategy<Value = [f64; 4]> {
    // Within the shipped soft limits of q1..q4.
    (
        -80.0..=90.0f64,
        -80.0..=80.0f64,
        -90.0..=90.0f64,
        -90.0..=90.0f64,
    )
        .prop_map(|(a, b, c, d)| [a, b, c, d])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn full_stretch_poses_are_found_and_both_elbows_agree(q in arm_angles()) {
        let arm = arm();
        // Elbow straight: the wrist centre at exactly the two links' span.
        let pose = [q[0], q[1], 0.0, q[3], arm.ik.wrist_roll_deg];
        let Some(pitch) = pitch_of(&arm, &pose) else { return Ok(()) };
        let target = target_of(&arm, &pose);
        let s = arm.solve(target, Some(pitch), None);
        let chosen = s.chosen_candidate().expect("the pose itself is a solution");
        prop_assert!(reaches(&arm, chosen, target, 0.01));
        prop_assert!(arm.limit_violation(&chosen.joints_deg.unwrap()).is_none());
        // The branch that found the pose found it twice: elbow up and down are one solution.
        let own: Vec<_> = elbow_pairs(&s.candidates)
            .into_iter()
            .filter(|(up, down)| max_diff(up, &pose) < 1e-3 || max_diff(down, &pose) < 1e-3)
            .collect();
        prop_assert!(!own.is_empty());
        for (up, down) in own {
            prop_assert!(max_diff(&up, &down) < 1e-3, "{:?} vs {:?}", up, down);
        }
        // The sweep passes the same geometry at every pitch and must not panic either; it
        // finds the pose whenever the pose's pitch is one it sweeps.
        let swept = arm.solve(target, None, None);
        if (arm.ik.pitch_min_deg..=arm.ik.pitch_max_deg).contains(&pitch) {
            prop_assert!(swept.chosen.is_some());
        }
    }

    #[test]
    fn fully_folded_targets_are_solved_and_refused_for_the_elbow(q in arm_angles()) {
        let arm = arm();
        // Elbow folded back on the upper arm: beyond its soft limit, but a real geometry.
        let pose = [q[0], q[1], 180.0, q[3], arm.ik.wrist_roll_deg];
        let Some(pitch) = pitch_of(&arm, &pose) else { return Ok(()) };
        let target = target_of(&arm, &pose);
        let s = arm.solve(target, Some(pitch), None);
        let exact: Vec<&IkCandidate> = s
            .candidates
            .iter()
            .filter(|c| reaches(&arm, c, target, 1e-6))
            .collect();
        prop_assert!(!exact.is_empty(), "the folded pose is a solution: {:?}", s.candidates);
        for c in exact {
            let q = c.joints_deg.unwrap();
            if q[2].abs() > 179.0 {
                let elbow_refused = matches!(
                    c.rejected,
                    Some(Rejection::JointLimit { joint: Joint::Elbow, .. })
                );
                prop_assert!(elbow_refused, "{:?}", c.rejected);
            }
        }
        for (up, down) in elbow_pairs(&s.candidates) {
            if up[2].abs() > 179.0 && down[2].abs() > 179.0 {
                prop_assert!(max_diff(&up, &down) < 1e-3, "{:?} vs {:?}", up, down);
            }
        }
    }

    #[test]
    fn a_wrist_centre_on_the_base_axis_is_solved_exactly(
        azimuth in -80.0..=90.0f64,
        z in -60.0..=200.0f64,
    ) {
        let arm = arm();
        // Straight down, the wrist centre sits one bracket length inwards of the tool point.
        let bracket = arm.chain.rows[3].a_mm;
        let (s, c) = azimuth.to_radians().sin_cos();
        let target = [bracket * c, bracket * s, z];
        let solution = arm.solve(target, Some(90.0), None);
        for cand in &solution.candidates {
            let out_of_reach = matches!(cand.rejected, Some(Rejection::OutOfReach { .. }));
            prop_assert!(
                out_of_reach || reaches(&arm, cand, target, 1e-6),
                "{:?}",
                cand
            );
        }
        // Between the links' span the wrist centre is reachable: some candidate has angles.
        let wrist_height = z - arm.chain.rows[0].d_mm + arm.chain.rows[4].d_mm;
        let (l2, l3) = (arm.chain.rows[1].a_mm, arm.chain.rows[2].a_mm);
        if wrist_height.abs() > (l2 - l3).abs() + 1e-6 && wrist_height.abs() < l2 + l3 - 1e-6 {
            prop_assert!(solution.candidates.iter().any(|c| c.joints_deg.is_some()));
        }
        // The tool point on the axis itself, at any swept pitch.
        let on_axis = arm.solve([0.0, 0.0, z], None, None);
        for cand in &on_axis.candidates {
            let out_of_reach = matches!(cand.rejected, Some(Rejection::OutOfReach { .. }));
            prop_assert!(out_of_reach || reaches(&arm, cand, [0.0, 0.0, z], 1e-6), "{:?}", cand);
        }
    }

    #[test]
    fn poses_at_the_ends_of_the_sweep_are_swept(
        q in arm_angles(),
        steep_end in any::<bool>(),
        step in 0.1..=30.0f64,
    ) {
        let mut arm = arm();
        arm.ik.pitch_step_deg = step;
        let end = if steep_end { arm.ik.pitch_max_deg } else { arm.ik.pitch_min_deg };
        // The pitch is linear in q4 with slope +-1: solve for the q4 that gives `end`.
        let roll = arm.ik.wrist_roll_deg;
        let at = |q4: f64| [q[0], q[1], q[2], q4, roll];
        let (Some(p0), Some(p1)) = (pitch_of(&arm, &at(0.0)), pitch_of(&arm, &at(1.0))) else {
            return Ok(());
        };
        let q4 = (end - p0) / (p1 - p0);
        prop_assume!((-90.0..=90.0).contains(&q4));
        let pose = at(q4);
        prop_assume!(pitch_of(&arm, &pose).is_some_and(|p| (p - end).abs() < 1e-6));
        let target = target_of(&arm, &pose);
        let fixed = arm.solve(target, Some(end), None);
        let usable_at_end = fixed.candidates.iter().any(|c| c.is_usable());
        prop_assume!(usable_at_end);
        let swept = arm.solve(target, None, None);
        prop_assert!(
            swept.candidates.iter().any(|c| c.pitch_deg == end && c.is_usable()),
            "step {}: the sweep skipped its end {}",
            step,
            end
        );
        let chosen = swept.chosen_candidate().expect("usable at the sweep's end");
        prop_assert!(reaches(&arm, chosen, target, 0.5));
    }

    #[test]
    fn a_joint_exactly_on_its_limit_is_within_limits(
        q in arm_angles(),
        joint in 0usize..4,
        at_max in any::<bool>(),
    ) {
        let arm = arm();
        let (min, max) = arm.limits_deg[joint];
        let mut pose = [q[0], q[1], q[2], q[3], arm.ik.wrist_roll_deg];
        pose[joint] = if at_max { max } else { min };
        let Some(pitch) = pitch_of(&arm, &pose) else { return Ok(()) };
        let target = target_of(&arm, &pose);
        let s = arm.solve(target, Some(pitch), None);
        let chosen = s.chosen_candidate().expect("the pose on its limit is a solution");
        let qc = chosen.joints_deg.unwrap();
        prop_assert!(arm.limit_violation(&qc).is_none(), "{:?}", qc);
        prop_assert!(reaches(&arm, chosen, target, 0.01));
    }
}
