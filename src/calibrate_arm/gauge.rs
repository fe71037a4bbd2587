//! The tuning gauge: how far the camera a registration measured stands from where the arm's
//! model puts it (the servo angles through the config's offsets and gains, the shoulder's sag,
//! the DH table and the camera bracket), and which joint's offset would explain the difference
//! best, with how much to change it. One view is enough; no simulator truth is used, so it
//! works on a real arm. Pure.

use super::model::{ArmModelFixed, ArmParams, Param, View};
use super::setup::{nominal, nominal_params};
use crate::config::Config;
use crate::joint::Joint;
use nalgebra::{DVector, Isometry3};

/// Gauss–Newton steps per joint (each a one-parameter fit of the view's pixel residuals).
const STEPS: usize = 6;
/// Halvings of a step that makes the residual worse before the joint gives up.
const HALVINGS: usize = 6;

/// The model a registration is held against.
#[derive(Debug, Clone, PartialEq)]
pub struct Gauge {
    model: ArmModelFixed,
    params: ArmParams,
}

/// What one joint's offset would make of the difference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLean {
    pub joint: Joint,
    /// The change of `joints.<joint>.offset_deg` that best explains the view alone, deg.
    pub offset_change_deg: f64,
    /// How much of the pixel residual that change removes, 0..1 (1: all of it).
    pub explained: f64,
}

/// One registration held against the model.
#[derive(Debug, Clone, PartialEq)]
pub struct GaugeReading {
    /// Measured minus predicted camera centre, robot frame: its length, mm.
    pub translation_mm: f64,
    /// The angle between the measured and the predicted camera orientation, deg.
    pub rotation_deg: f64,
    /// RMS of the board corners' pixels as predicted minus as measured, px.
    pub residual_px: f64,
    /// Every joint whose offset moves the camera (the ones up to its mount frame), in order.
    pub joints: Vec<JointLean>,
}

impl GaugeReading {
    /// The joint whose offset alone explains the most.
    pub fn best(&self) -> Option<&JointLean> {
        self.joints
            .iter()
            .filter(|l| l.explained.is_finite())
            .max_by(|a, b| a.explained.total_cmp(&b.explained))
    }
}

impl Gauge {
    /// The model as the config describes it (its offsets, gains, compliance, links, bracket).
    pub fn from_config(config: &Config) -> Gauge {
        Gauge {
            model: nominal(config),
            params: nominal_params(config),
        }
    }

    /// Holds a registration against the model: `servo_deg` the servo angles of q1..q5 the arm
    /// stands at (as the firmware got them), `board_in_camera` the board's pose the camera
    /// measured there (board point -> camera frame).
    pub fn read(&self, servo_deg: &[f64; 5], board_in_camera: &Isometry3<f64>) -> GaugeReading {
        let view = View {
            servo_deg: *servo_deg,
            // How the joints last moved is not known here: no play is modelled.
            approach: [0.0; 5],
            board_in_camera: *board_in_camera,
            jaws: Vec::new(),
        };
        let r0 = self.residuals(&self.params, &view);
        let (translation_mm, rotation_deg) = self.model.camera_error(&self.params, &view);
        let joints = Joint::ARM
            .into_iter()
            .take(self.model.mount_frame)
            .map(|joint| self.lean(joint, &view, &r0))
            .collect();
        GaugeReading {
            translation_mm,
            rotation_deg,
            residual_px: super::solve::rms(&r0),
            joints,
        }
    }

    fn residuals(&self, p: &ArmParams, view: &View) -> DVector<f64> {
        let mut out = Vec::with_capacity(self.model.board_points.len() * 2);
        self.model.residuals(p, view, &mut out);
        DVector::from_vec(out)
    }

    /// The offset change of `joint` alone that best fits the view (Gauss–Newton in one
    /// parameter, each step halved while it makes the residual worse).
    fn lean(&self, joint: Joint, view: &View, r0: &DVector<f64>) -> JointLean {
        let param = Param::Offset(joint);
        let start = self.params.get(param);
        let at = |x: f64| {
            let mut p = self.params.clone();
            p.set(param, start + x);
            p
        };
        let mut x = 0.0;
        let mut r = r0.clone();
        for _ in 0..STEPS {
            let h = param.step();
            let column =
                (self.residuals(&at(x + h), view) - self.residuals(&at(x - h), view)) / (2.0 * h);
            let norm = column.norm_squared();
            if norm <= f64::EPSILON {
                break;
            }
            let mut step = -column.dot(&r) / norm;
            let mut better = None;
            for _ in 0..HALVINGS {
                let tried = self.residuals(&at(x + step), view);
                if tried.norm_squared() < r.norm_squared() {
                    better = Some(tried);
                    break;
                }
                step /= 2.0;
            }
            let Some(tried) = better else { break };
            x += step;
            r = tried;
        }
        let before = r0.norm_squared();
        let explained = if before > 0.0 {
            (1.0 - r.norm_squared() / before).clamp(0.0, 1.0)
        } else {
            0.0
        };
        JointLean {
            joint,
            offset_change_deg: x,
            explained,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn servo(config: &Config, q: [f64; 5]) -> [f64; 5] {
        let map = crate::servo::ServoMap::from_config(config);
        let mut s = [0.0; 5];
        for ((slot, j), v) in s.iter_mut().zip(Joint::ARM).zip(q) {
            *slot = map.servo_from_joint(j, v).round();
        }
        s
    }

    /// Poses near the survey pose that see the board.
    fn poses(config: &Config) -> Vec<[f64; 5]> {
        let [a, b, c, d, e] = config.poses.survey_deg;
        vec![
            [a, b, c, d, e],
            [a + 8.0, b - 3.0, c + 4.0, d - 2.0, e],
            [a - 6.0, b + 2.0, c - 3.0, d + 3.0, e],
        ]
    }

    /// The board as a camera on an arm with `truth` would see it at `servo`.
    fn measured(config: &Config, truth: &ArmParams, servo: &[f64; 5]) -> Isometry3<f64> {
        nominal(config).board_in_camera(truth, servo, &[0.0; 5])
    }

    #[test]
    fn one_joints_offset_error_points_at_that_joint_with_its_sign_and_size() {
        let config = crate::config::shipped();
        let gauge = Gauge::from_config(&config);
        for joint in [
            Joint::Base,
            Joint::Shoulder,
            Joint::Elbow,
            Joint::WristPitch,
        ] {
            for error in [3.0, -2.0] {
                for q in poses(&config) {
                    let s = servo(&config, q);
                    let mut truth = nominal_params(&config);
                    truth.offset_deg[joint.index()] += error;
                    let reading = gauge.read(&s, &measured(&config, &truth, &s));
                    let best = reading.best().unwrap();
                    assert_eq!(best.joint, joint, "{joint} {error} at {q:?}: {reading:?}");
                    assert!(
                        (best.offset_change_deg - error).abs() < 0.05,
                        "{joint} {error} at {q:?}: {reading:?}"
                    );
                    assert!(best.explained > 0.999, "{reading:?}");
                    assert!(reading.residual_px > 1.0 && reading.rotation_deg > 1.5);
                    // The others explain less.
                    for other in reading.joints.iter().filter(|l| l.joint != joint) {
                        assert!(other.explained < best.explained - 1e-3, "{reading:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_model_that_matches_reads_zero_and_the_wrist_roll_is_not_a_suspect() {
        let config = crate::config::shipped();
        let gauge = Gauge::from_config(&config);
        let s = servo(&config, config.poses.survey_deg);
        let reading = gauge.read(&s, &measured(&config, &nominal_params(&config), &s));
        assert!(reading.residual_px < 1e-6, "{reading:?}");
        assert!(reading.translation_mm < 1e-6 && reading.rotation_deg < 1e-6);
        assert!(
            reading
                .joints
                .iter()
                .all(|l| l.offset_change_deg.abs() < 1e-6)
        );
        // The camera rides on frame 4: the roll's offset never moves it.
        assert_eq!(reading.joints.len(), config.camera.mount.frame);
        assert!(reading.joints.iter().all(|l| l.joint != Joint::WristRoll));
    }

    #[test]
    fn halfway_tuned_the_gauge_shows_what_is_left() {
        let mut config = crate::config::shipped();
        let s = servo(&config, config.poses.survey_deg);
        let mut truth = nominal_params(&config);
        truth.offset_deg[0] = 3.0;
        let board = measured(&config, &truth, &s);
        let before = Gauge::from_config(&config).read(&s, &board);
        config.joints.base.offset_deg = 2.0;
        // The arm re-moves to the same joint angles with the new offset: the servo differs.
        let s2 = servo(&config, config.poses.survey_deg);
        let after = Gauge::from_config(&config).read(&s2, &measured(&config, &truth, &s2));
        let left = after.best().unwrap();
        assert_eq!(left.joint, Joint::Base);
        assert!((left.offset_change_deg - 1.0).abs() < 0.05, "{after:?}");
        assert!(after.rotation_deg < before.rotation_deg / 2.0);
    }
}
