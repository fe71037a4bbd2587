//! Forward kinematics from the config's DH table.

use crate::config::DhRow;
use crate::joint::ArmJointsDeg;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// The DH chain of the five arm joints.
#[derive(Debug, Clone, PartialEq)]
pub struct DhChain {
    pub rows: [DhRow; 5],
}

/// Where the tool point is and which way the gripper points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolPose {
    pub position_mm: Vector3<f64>,
    /// Unit z axis of frame 5: the direction the jaws approach along.
    pub approach: Vector3<f64>,
}

impl DhChain {
    /// The DH angle of joint `i` (0-based) in radians for joint angle `q_deg`.
    pub fn theta_rad(&self, i: usize, q_deg: f64) -> f64 {
        let row = &self.rows[i];
        (f64::from(row.theta_sign) * q_deg + row.theta_offset_deg).to_radians()
    }

    /// Inverse of [`DhChain::theta_rad`]: the joint angle (deg) that gives DH angle `theta_rad`,
    /// wrapped to (-180, 180].
    pub fn joint_deg(&self, i: usize, theta_rad: f64) -> f64 {
        let row = &self.rows[i];
        wrap_deg((theta_rad.to_degrees() - row.theta_offset_deg) * f64::from(row.theta_sign))
    }

    /// `T_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)` for one row.
    pub fn link(&self, i: usize, q_deg: f64) -> Isometry3<f64> {
        let row = &self.rows[i];
        let (st, ct) = self.theta_rad(i, q_deg).sin_cos();
        let (sa, ca) = row.alpha_deg.to_radians().sin_cos();
        let rotation = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
        let translation = Translation3::new(row.a_mm * ct, row.a_mm * st, row.d_mm);
        let rotation =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation));
        Isometry3::from_parts(translation, rotation)
    }

    /// Base-to-frame transforms of frames 1..=5 (index 0 is frame 1).
    pub fn frames(&self, q_deg: &ArmJointsDeg) -> [Isometry3<f64>; 5] {
        let mut out = [Isometry3::identity(); 5];
        let mut acc = Isometry3::identity();
        for (i, q) in q_deg.iter().enumerate() {
            acc *= self.link(i, *q);
            out[i] = acc;
        }
        out
    }

    /// The tool point (origin of frame 5) and its approach axis.
    pub fn tool(&self, q_deg: &ArmJointsDeg) -> ToolPose {
        let t = self.frames(q_deg)[4];
        ToolPose {
            position_mm: (t * Point3::origin()).coords,
            approach: t * Vector3::z(),
        }
    }
}

/// Wraps degrees to (-180, 180].
pub fn wrap_deg(deg: f64) -> f64 {
    let w = deg.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_range() {
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(45.0), 45.0);
    }
}
