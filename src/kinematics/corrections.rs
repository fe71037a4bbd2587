//! The paper's hand-tuned, position-dependent joint corrections, as data from the config.

use crate::config::{Axis, Correction};
use crate::joint::ArmJointsDeg;

/// Adds every correction whose condition holds for `target_mm` to the joint angles.
/// A correction naming the gripper cannot occur (validation refuses it); it would find no
/// slot among q1..q5 and change nothing.
pub fn apply_corrections(
    list: &[Correction],
    target_mm: [f64; 3],
    joints: ArmJointsDeg,
) -> ArmJointsDeg {
    let mut out = joints;
    for c in list {
        let coordinate = match c.axis {
            Axis::X => target_mm[0],
            Axis::Y => target_mm[1],
            Axis::Z => target_mm[2],
        };
        let applies = c.below_mm.is_some_and(|t| coordinate < t)
            || c.above_mm.is_some_and(|t| coordinate > t);
        if applies && let Some(angle) = out.get_mut(c.joint.index()) {
            *angle += c.add_deg;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::Joint;

    fn base_minus_six_below_y67() -> Correction {
        Correction {
            joint: Joint::Base,
            add_deg: -6.0,
            axis: Axis::Y,
            below_mm: Some(67.0),
            above_mm: None,
        }
    }

    #[test]
    fn applies_only_when_the_condition_holds() {
        let list = [base_minus_six_below_y67()];
        let q = [10.0, 20.0, 30.0, 40.0, -10.0];
        assert_eq!(apply_corrections(&list, [200.0, 50.0, 50.0], q)[0], 4.0);
        assert_eq!(apply_corrections(&list, [200.0, 80.0, 50.0], q), q);
    }
}
