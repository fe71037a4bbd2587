//! Whether a fit may be written: every joint offset observable and sure enough, residuals
//! small on the fitted and on the held-out views, every value within its limits.

use super::model::{ArmModelFixed, ArmParams, Param, View};
use super::solve::{Fit, board_residuals, rms};
use super::whiten::Whitener;
use crate::config::NoiseModel;
use crate::joint::Joint;

/// The limits a fit is held to (`[calibration]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Joints whose offsets must be found, or nothing is written.
    pub required: Vec<Joint>,
    pub max_offset_deg: f64,
    pub gain_range: [f64; 2],
    pub max_sigma_deg: f64,
    pub max_residual_px: f64,
    /// The noise model the fit was weighed by: the views (fitted and held out) are then
    /// held to its chi-square per degree of freedom (`max_chi2_per_dof`) instead of to
    /// `max_residual_px` (the joints' jitter alone moves the corners a pixel or two).
    pub noise: Option<NoiseModel>,
}

/// A fit with its checks.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    /// RMS on the held-out views with the starting and the fitted parameters, px.
    pub held_out_px: Option<[f64; 2]>,
    /// Mean camera centre error over the fitted views, before and after, mm.
    pub camera_mm: [f64; 2],
    /// Mean camera orientation error over the fitted views, before and after, deg.
    pub camera_deg: [f64; 2],
    /// Mean camera centre error over the held-out views, after, mm.
    pub held_out_mm: Option<f64>,
    /// With the noise model: the held-out views' weighed residual (chi-square) per number
    /// they measured.
    pub held_out_chi2: Option<f64>,
    /// Why the fit must not be written; empty when it may.
    pub refusals: Vec<String>,
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// Holds `fit` (from `start`) against `limits`, `held_out` views included.
pub fn judge(
    model: &ArmModelFixed,
    start: &ArmParams,
    fit: &Fit,
    fitted: &[View],
    held_out: &[View],
    limits: &Limits,
) -> Judged {
    let mut refusals = Vec::new();
    for &joint in &limits.required {
        let p = Param::Offset(joint);
        if let Some(u) = fit.unobservable.iter().find(|u| u.param == p) {
            let with: Vec<String> = u.confounded_with.iter().map(Param::name).collect();
            refusals.push(if with.is_empty() {
                format!(
                    "the {} offset is not observable from these views",
                    joint.key()
                )
            } else {
                format!(
                    "the {} offset is not observable from these views (it cannot be told from {})",
                    joint.key(),
                    with.join(", ")
                )
            });
        }
    }
    for e in &fit.estimates {
        match e.param {
            Param::Offset(j) => {
                if !e.sigma.is_finite() || e.sigma > limits.max_sigma_deg {
                    refusals.push(format!(
                        "the {} offset is too uncertain: sigma {:.2} deg > {} deg",
                        j.key(),
                        e.sigma,
                        limits.max_sigma_deg
                    ));
                }
                if e.value.abs() > limits.max_offset_deg {
                    refusals.push(format!(
                        "the {} offset {:.2} deg is beyond the limit of {} deg",
                        j.key(),
                        e.value,
                        limits.max_offset_deg
                    ));
                }
            }
            Param::Gain(j) => {
                let [lo, hi] = limits.gain_range;
                if !(lo..=hi).contains(&e.value) {
                    refusals.push(format!(
                        "the {} gain {:.4} is outside {lo}..{hi}",
                        j.key(),
                        e.value
                    ));
                }
            }
            _ => {}
        }
    }
    if limits.noise.is_none() && fit.rms_after_px > limits.max_residual_px {
        refusals.push(format!(
            "the residual after the fit, {:.2} px RMS, is larger than {} px",
            fit.rms_after_px, limits.max_residual_px
        ));
    }
    let max_chi2 = limits.noise.as_ref().map(|n| n.max_chi2_per_dof);
    if let (Some(chi2), Some(max)) = (fit.chi2_per_dof, max_chi2)
        && chi2 > max
    {
        refusals.push(format!(
            "the views scatter {:.1} times as much as the noise model allows (chi-square per \
             degree of freedom {chi2:.2} > {}): the model misses something the arm has",
            chi2.sqrt(),
            max
        ));
    }
    let held_out_px = (!held_out.is_empty()).then(|| {
        [
            rms(&board_residuals(model, start, held_out)),
            rms(&board_residuals(model, &fit.params, held_out)),
        ]
    });
    let held_out_chi2 = limits
        .noise
        .as_ref()
        .filter(|_| !held_out.is_empty())
        .map(|n| {
            let w = Whitener::new(model, &fit.params, held_out, n);
            let numbers: f64 = held_out.iter().map(ArmModelFixed::numbers).sum();
            w.residuals(model, &fit.params, held_out).norm_squared() / numbers.max(1.0)
        });
    if let (Some(chi2), Some(max)) = (held_out_chi2, max_chi2)
        && chi2 > max
    {
        refusals.push(format!(
            "the held-out views disagree with the fit: chi-square per number {chi2:.2} > {max}"
        ));
    }
    if let Some([_, after]) = held_out_px
        && limits.noise.is_none()
        && after > limits.max_residual_px
    {
        refusals.push(format!(
            "the held-out views disagree with the fit: {after:.2} px RMS > {} px",
            limits.max_residual_px
        ));
    }
    let errors = |p: &ArmParams, views: &[View]| -> (f64, f64) {
        let e: Vec<(f64, f64)> = views.iter().map(|v| model.camera_error(p, v)).collect();
        (mean(e.iter().map(|x| x.0)), mean(e.iter().map(|x| x.1)))
    };
    let before = errors(start, fitted);
    let after = errors(&fit.params, fitted);
    Judged {
        held_out_px,
        camera_mm: [before.0, after.0],
        camera_deg: [before.1, after.1],
        held_out_mm: (!held_out.is_empty()).then(|| errors(&fit.params, held_out).0),
        held_out_chi2,
        refusals,
    }
}
