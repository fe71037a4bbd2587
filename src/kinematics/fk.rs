//! Forward kinematics from the config's DH table.

use crate::config::DhRow;
use crate::joint::ArmJointsDeg;
use nalgebra::{
    Isometry3, IsometryMatrix3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};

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

impl DhRow {
    /// The DH angle of this joint in radians for joint angle `q_deg`.
    pub fn theta_rad(&self, q_deg: f64) -> f64 {
        (f64::from(self.theta_sign) * q_deg + self.theta_offset_deg).to_radians()
    }

    /// Inverse of [`DhRow::theta_rad`]: the joint angle (deg) that gives DH angle `theta_rad`,
    /// wrapped to (-180, 180].
    pub fn joint_deg(&self, theta_rad: f64) -> f64 {
        wrap_deg((theta_rad.to_degrees() - self.theta_offset_deg) * f64::from(self.theta_sign))
    }

    /// `T_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)` for this row.
    pub fn link(&self, q_deg: f64) -> IsometryMatrix3<f64> {
        let (st, ct) = self.theta_rad(q_deg).sin_cos();
        let (sa, ca) = self.alpha_deg.to_radians().sin_cos();
        let rotation = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
        let translation = Translation3::new(self.a_mm * ct, self.a_mm * st, self.d_mm);
        IsometryMatrix3::from_parts(translation, Rotation3::from_matrix_unchecked(rotation))
    }
}

impl DhChain {
    /// Base-to-frame transforms of frames 1..=5 as rotation matrices (index 0 is frame 1).
    pub fn frame_matrices(&self, q_deg: &ArmJointsDeg) -> [IsometryMatrix3<f64>; 5] {
        let mut out = [IsometryMatrix3::identity(); 5];
        let mut acc = IsometryMatrix3::identity();
        for ((frame, row), q) in out.iter_mut().zip(&self.rows).zip(q_deg) {
            acc *= row.link(*q);
            *frame = acc;
        }
        out
    }

    /// Base-to-frame transforms of frames 1..=5 (index 0 is frame 1).
    pub fn frames(&self, q_deg: &ArmJointsDeg) -> [Isometry3<f64>; 5] {
        self.frame_matrices(q_deg).map(|t| {
            Isometry3::from_parts(
                t.translation,
                UnitQuaternion::from_rotation_matrix(&t.rotation),
            )
        })
    }

    /// The tool point (origin of frame 5) and its approach axis.
    ///
    /// ```
    /// use visarm::{config::Config, kinematics::Arm};
    /// let config = Config::load("config/visarm.toml".as_ref()).unwrap();
    /// let tool = Arm::from_config(&config).chain.tool(&[0.0; 5]);
    /// // Arm straight up: the grasp point is 467 mm above the base, 25 mm behind its axis.
    /// assert!((tool.position_mm.z - 467.0).abs() < 1e-9 && (tool.position_mm.x + 25.0).abs() < 1e-9);
    /// ```
    pub fn tool(&self, q_deg: &ArmJointsDeg) -> ToolPose {
        let t = self.frame_matrices(q_deg)[4];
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

/// Wraps an angle to [-45, 45): a cube looks the same every quarter turn.
pub fn wrap_quarter_deg(deg: f64) -> f64 {
    (deg + 45.0).rem_euclid(90.0) - 45.0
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
