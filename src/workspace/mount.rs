//! Where the camera rides on the arm, from `[camera.mount]`: its optical frame (x right, y down,
//! z forward) in the DH frame its bracket is bolted to, and from there in the robot frame for
//! given joint angles.

use crate::config::CameraMount as MountConfig;
use crate::joint::ArmJointsDeg;
use crate::kinematics::DhChain;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// The camera's optical frame relative to DH frame `frame`: translation (mm) and roll, pitch,
/// yaw (deg) about x, y, z, composed R = Rz(yaw) Ry(pitch) Rx(roll).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraMount {
    /// The DH frame (1..=5; 0 is the robot's base).
    pub frame: usize,
    pub in_frame: Isometry3<f64>,
}

impl CameraMount {
    pub fn from_config(mount: &MountConfig) -> Self {
        let [tx, ty, tz] = mount.translation_mm;
        let [r, p, y] = mount.rotation_rpy_deg.map(f64::to_radians);
        CameraMount {
            frame: mount.frame,
            in_frame: Isometry3::from_parts(
                Translation3::new(tx, ty, tz),
                UnitQuaternion::from_euler_angles(r, p, y),
            ),
        }
    }

    /// The DH frame the bracket is bolted to, in the robot frame, at joint angles `q`.
    /// Validation keeps `frame` within 1..=5; frame 0 (or one beyond the chain, which only a
    /// hand-built mount can name) is the robot's base.
    pub fn bracket_to_robot(&self, chain: &DhChain, q: &ArmJointsDeg) -> Isometry3<f64> {
        self.frame
            .checked_sub(1)
            .and_then(|i| chain.frames(q).get(i).copied())
            .unwrap_or_else(Isometry3::identity)
    }

    /// Camera-to-robot transform at joint angles `q` (the true ones to render, the commanded
    /// ones to predict).
    pub fn camera_to_robot(&self, chain: &DhChain, q: &ArmJointsDeg) -> Isometry3<f64> {
        self.bracket_to_robot(chain, q) * self.in_frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn the_camera_rides_on_its_dh_frame_and_frame_zero_is_the_base() {
        let config = crate::config::shipped();
        let chain = DhChain { rows: config.dh };
        let q = [10.0, 40.0, 60.0, -20.0, 15.0];
        let mut mount = CameraMount::from_config(&config.camera.mount);
        let frame = chain.frames(&q)[mount.frame - 1];
        let cam = mount.camera_to_robot(&chain, &q);
        let origin = cam * Point3::origin();
        let want = frame * (mount.in_frame * Point3::origin());
        assert!((origin - want).norm() < 1e-12, "{origin} vs {want}");
        mount.frame = 0;
        assert_eq!(mount.camera_to_robot(&chain, &q), mount.in_frame);
        mount.frame = 6;
        assert_eq!(mount.camera_to_robot(&chain, &q), mount.in_frame);
    }
}
