//! How sure a fit is where it matters: the fit's covariance carried to the tool point at the
//! poses the arm picks from and drops at (the board's corners and centre at the pick
//! height, and the bins' points, as the planner reaches them with the fitted values). An offset unsure on its own may still put
//! the tool in one place when it trades with a gain or a link in the same views; this says
//! how far the tool may be off, mm. Pure.

use super::model::ArmModelFixed;
use super::solve::{Fit, central_difference};
use crate::config::Config;
use crate::joint::Joint;
use crate::kinematics::Arm;
use crate::servo::ServoMap;
use crate::workspace::BoardGeometry;
use nalgebra::{DVector, Matrix3, Vector3};

/// The tool point's uncertainty at the pick poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolSigma {
    /// The largest standard deviation along any direction, over the board's poses, mm.
    pub max_mm: f64,
    /// ... over the bins' poses, mm (`None`: none reached).
    pub bins_max_mm: Option<f64>,
    /// Pick poses it was carried to (those the planner reaches).
    pub poses: usize,
}

/// The targets: the board's four outer corners and its centre at the pick height, then the
/// bins' points (the views do not reach out there: the fit is extrapolated), robot frame, mm.
fn targets(config: &Config) -> Vec<[f64; 3]> {
    let board = BoardGeometry::from_config(&config.board);
    let corners = board.outer_corners_robot();
    let z = config.motion.pick_z_mm;
    let n = corners.len().max(1) as f64;
    let centre = corners
        .iter()
        .fold(Vector3::zeros(), |a, c| a + c.coords / n);
    corners
        .iter()
        .map(|c| c.coords)
        .chain([centre])
        .map(|c| [c.x, c.y, z])
        .chain(config.bins.values().copied())
        .collect()
}

/// The fit's covariance carried to the tool point at the pick poses of `fitted` (the config
/// as it would be written; its planner chooses the poses and sends the servo angles); `None`
/// when the fit has no covariance or the planner reaches none of them.
pub fn tool_sigma(model: &ArmModelFixed, fit: &Fit, fitted: &Config) -> Option<ToolSigma> {
    let cov = fit.covariance.as_ref()?;
    let arm = Arm::from_config(fitted);
    let map = ServoMap::from_config(fitted);
    let mut max_mm: f64 = 0.0;
    let mut bins_max_mm: Option<f64> = None;
    let mut poses = 0;
    let board_targets = 5;
    let params: Vec<_> = fit.estimates.iter().map(|e| e.param).collect();
    for (k, target) in targets(fitted).into_iter().enumerate() {
        let Some(q) = arm
            .solve(target, None, None)
            .chosen_candidate()
            .and_then(|c| c.joints_deg)
        else {
            continue;
        };
        let mut servo = [0.0; 5];
        for ((slot, j), v) in servo.iter_mut().zip(Joint::ARM).zip(q) {
            *slot = map.servo_from_joint(j, v);
        }
        let j = central_difference(&fit.params, &params, |p| {
            DVector::from_column_slice(model.tool_point(p, &servo).as_slice())
        });
        let c = &j * cov * j.transpose();
        let c3 = Matrix3::from_iterator(c.iter().copied());
        let largest = c3.symmetric_eigenvalues().max().max(0.0).sqrt();
        if k < board_targets {
            max_mm = max_mm.max(largest);
            poses += 1;
        } else {
            bins_max_mm = Some(bins_max_mm.map_or(largest, |m| m.max(largest)));
        }
    }
    (poses > 0).then_some(ToolSigma {
        max_mm,
        bins_max_mm,
        poses,
    })
}
