//! The true arm's geometry: the `[[dh]]` table with `[sim.arm].dh_error` added, and the camera
//! bracket `[camera.mount]` with `[sim.arm].mount_error`. The simulator moves, grasps and
//! renders with these; the planner and the vision never see them (they keep the config's).

use crate::config::{Config, MountError};
use crate::kinematics::{Arm, DhChain};
use crate::workspace::CameraMount;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The DH chain the simulated arm truly has (the model's without a `[sim]` section).
pub fn true_chain(config: &Config) -> DhChain {
    let mut chain = Arm::from_config(config).chain;
    if let Some(sim) = &config.sim {
        let e = &sim.arm.dh_error;
        for (i, row) in chain.rows.iter_mut().enumerate() {
            row.a_mm += e.a_mm.get(i).copied().unwrap_or(0.0);
            row.d_mm += e.d_mm.get(i).copied().unwrap_or(0.0);
            row.alpha_deg += e.alpha_deg.get(i).copied().unwrap_or(0.0);
        }
    }
    chain
}

/// The camera bracket the simulated arm truly has (the model's without a `[sim]` section).
pub fn true_mount(config: &Config) -> CameraMount {
    let mut mount = CameraMount::from_config(&config.camera.mount);
    if let Some(sim) = &config.sim {
        mount.in_frame = with_error(&mount.in_frame, &sim.arm.mount_error);
    }
    mount
}

/// `in_frame` moved by `error`: the translation added in the mount frame's axes, then turned
/// about the camera's own centre and axes.
pub fn with_error(in_frame: &Isometry3<f64>, error: &MountError) -> Isometry3<f64> {
    let [x, y, z] = error.translation_mm;
    let [r, p, yaw] = error.rotation_rpy_deg.map(f64::to_radians);
    let translation = in_frame.translation.vector + Vector3::new(x, y, z);
    Isometry3::from_parts(
        Translation3::from(translation),
        in_frame.rotation * UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_errors_are_the_model_and_errors_move_it() {
        let mut config = crate::config::shipped();
        assert_eq!(true_chain(&config), Arm::from_config(&config).chain);
        assert_eq!(
            true_mount(&config),
            CameraMount::from_config(&config.camera.mount)
        );
        let sim = config.sim.as_mut().unwrap();
        sim.arm.dh_error.a_mm[1] = 2.0;
        sim.arm.mount_error.translation_mm = [1.0, 0.0, 0.0];
        sim.arm.mount_error.rotation_rpy_deg = [0.0, 0.0, 3.0];
        let chain = true_chain(&config);
        assert_eq!(chain.rows[1].a_mm, 122.0);
        let nominal = CameraMount::from_config(&config.camera.mount).in_frame;
        let mount = true_mount(&config).in_frame;
        let moved = mount.translation.vector - nominal.translation.vector;
        assert!((moved - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        // The optical axis turned by 3 degrees about the camera's own z (it stays put).
        let z0 = nominal.rotation * Vector3::z();
        let z1 = mount.rotation * Vector3::z();
        assert!((z0 - z1).norm() < 1e-12);
        let angle = nominal.rotation.angle_to(&mount.rotation).to_degrees();
        assert!((angle - 3.0).abs() < 1e-9, "{angle}");
    }
}
