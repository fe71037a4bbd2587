//! The shoulder's sag under gravity: a compliant shoulder turns by its compliance times the
//! gravity torque of the payload about it, each mass times its lever arm (how far it drops per
//! radian of shoulder turn). The simulator uses this with its true numbers to move the arm;
//! the planner uses it with the rig's calibrated estimate to aim where the arm will really go.

use super::fk::DhChain;
use crate::joint::ArmJointsDeg;
use nalgebra::{Point3, Vector3};

/// Finite-difference step of the lever arm, deg.
const LEVER_STEP_DEG: f64 = 0.01;

/// A mass carried by the arm: `point_mm` in the coordinates of DH frame `frame` (1..=5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    pub mass_kg: f64,
    pub frame: usize,
    pub point_mm: Vector3<f64>,
}

/// Shoulder sag (deg, added to q2) at unsagged joint angles `q`.
pub fn shoulder_sag_deg(
    chain: &DhChain,
    q: &ArmJointsDeg,
    payloads: &[Payload],
    compliance_deg_per_kg_m: f64,
) -> f64 {
    if compliance_deg_per_kg_m == 0.0 {
        return 0.0;
    }
    let heights = |q: &ArmJointsDeg| -> Vec<f64> {
        let frames = chain.frames(q);
        payloads
            .iter()
            .map(|p| {
                p.frame
                    .checked_sub(1)
                    .and_then(|i| frames.get(i))
                    .map_or(0.0, |f| (f * Point3::from(p.point_mm)).z)
            })
            .collect()
    };
    let mut up = *q;
    up[1] += LEVER_STEP_DEG;
    let mut down = *q;
    down[1] -= LEVER_STEP_DEG;
    let per_rad = 1.0 / (2.0 * LEVER_STEP_DEG.to_radians());
    let torque_kg_m: f64 = heights(&up)
        .iter()
        .zip(heights(&down))
        .zip(payloads)
        // Lever arm in metres: -dz/dq2 (mm per rad) / 1000.
        .map(|((hi, lo), p)| p.mass_kg * -(hi - lo) * per_rad / 1000.0)
        .sum();
    compliance_deg_per_kg_m * torque_kg_m
}

/// The shoulder angle to command so that, after sagging, the shoulder stands at `q[1]`.
pub fn compensate_sag(
    chain: &DhChain,
    q: &ArmJointsDeg,
    payloads: &[Payload],
    compliance_deg_per_kg_m: f64,
) -> ArmJointsDeg {
    let mut commanded = *q;
    // The sag changes little with the shoulder angle: two rounds settle it far below a servo
    // degree.
    for _ in 0..3 {
        let sag = shoulder_sag_deg(chain, &commanded, payloads, compliance_deg_per_kg_m);
        commanded[1] = q[1] - sag;
    }
    commanded
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensation_cancels_the_sag_it_predicts() {
        let config = crate::config::shipped();
        let chain = crate::kinematics::Arm::from_config(&config).chain;
        let camera = Payload {
            mass_kg: 0.12,
            frame: config.camera.mount.frame,
            point_mm: Vector3::from(config.camera.mount.translation_mm),
        };
        let q = [10.0, -45.0, 45.0, 60.0, 0.0];
        let sag = shoulder_sag_deg(&chain, &q, &[camera], 40.0);
        assert!(sag.abs() > 0.5, "a reaching arm sags: {sag}");
        let c = compensate_sag(&chain, &q, &[camera], 40.0);
        let after = c[1] + shoulder_sag_deg(&chain, &c, &[camera], 40.0);
        assert!((after - q[1]).abs() < 1e-3, "{after} vs {}", q[1]);
        assert_eq!(shoulder_sag_deg(&chain, &q, &[camera], 0.0), 0.0);
    }
}
