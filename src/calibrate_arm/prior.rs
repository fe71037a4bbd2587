//! The priors of a fit (maximum a posteriori): the steering prior that holds the running fit
//! that chooses each next view near the config's values (a handful of views cannot send it,
//! and the next view, astray), and the tolerance prior of the reported fit, which holds
//! what the views hardly see (a link's twist, a bracket's roll) within the arm's tolerances
//! and leaves the joint offsets free.

use super::model::{ArmParams, Param};
use crate::config::{SteerPrior, Tolerance};
use nalgebra::{DMatrix, DVector};

/// One prior standard deviation per kind of parameter, in its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Sigmas {
    /// A joint offset's; `None`: no prior (the views alone find it).
    pub offset_deg: Option<f64>,
    /// Every other kind's, as `[calibration.tolerance]` names them.
    pub others: Tolerance,
}

/// A prior: its sigmas and the weight that turns one sigma into the residuals' unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Prior {
    pub sigmas: Sigmas,
    /// One sigma weighs as this many residual units (1 for whitened residuals).
    pub weight: f64,
}

impl Sigmas {
    /// The steering prior (`[calibration.steer_prior]`; d and alpha as a link and the
    /// bracket's rotation).
    pub fn steer(p: &SteerPrior) -> Sigmas {
        Sigmas {
            offset_deg: Some(p.offset_deg),
            others: Tolerance {
                gain: p.gain,
                half_play_deg: p.half_play_deg,
                compliance_deg_per_kg_m: p.compliance_deg_per_kg_m,
                a_mm: p.a_mm,
                d_mm: p.a_mm,
                alpha_deg: p.mount_deg,
                mount_mm: p.mount_mm,
                mount_deg: p.mount_deg,
            },
        }
    }

    /// The tolerance prior (`[calibration.tolerance]`): joint offsets free.
    pub fn tolerance(t: &Tolerance) -> Sigmas {
        Sigmas {
            offset_deg: None,
            others: t.clone(),
        }
    }

    /// The prior sigma of `param`, `None` when it has none.
    pub fn of(&self, param: Param) -> Option<f64> {
        let t = &self.others;
        match param {
            Param::Offset(_) => self.offset_deg,
            Param::Gain(_) => Some(t.gain),
            Param::HalfPlay(_) => Some(t.half_play_deg),
            Param::Compliance => Some(t.compliance_deg_per_kg_m),
            Param::LinkA(_) => Some(t.a_mm),
            Param::LinkD(_) => Some(t.d_mm),
            Param::Alpha(_) => Some(t.alpha_deg),
            Param::Mount(i) if i < 3 => Some(t.mount_mm),
            Param::Mount(_) => Some(t.mount_deg),
        }
    }
}

#[cfg(test)]
/// The steering prior's sigma of `param` (an offset's included).
pub fn sigma(prior: &SteerPrior, param: Param) -> f64 {
    Sigmas::steer(prior).of(param).unwrap_or(prior.offset_deg)
}

/// The weight that turns "one steering sigma" into pixels of unweighed residuals: a view's
/// `per_view` residuals come from one registered pose (six numbers), so one sigma weighs as
/// the pixel noise over the view's six numbers.
pub fn steer_weight(prior: &SteerPrior, per_view: f64) -> f64 {
    prior.pixel_noise_px * (per_view / 6.0).max(1.0).sqrt()
}

/// The prior's residual rows (each parameter with a prior: its distance from `start` in its
/// sigmas, weighed) and their (diagonal) Jacobian over `params`.
pub fn rows(
    prior: &Prior,
    start: &ArmParams,
    p: &ArmParams,
    params: &[Param],
) -> (DVector<f64>, DMatrix<f64>) {
    let held: Vec<(usize, f64)> = params
        .iter()
        .enumerate()
        .filter_map(|(k, &q)| prior.sigmas.of(q).map(|s| (k, prior.weight / s)))
        .collect();
    let r = DVector::from_iterator(
        held.len(),
        held.iter()
            .filter_map(|&(k, w)| params.get(k).map(|&q| w * (p.get(q) - start.get(q)))),
    );
    let mut j = DMatrix::zeros(held.len(), params.len());
    for (row, &(k, w)) in held.iter().enumerate() {
        if let Some(x) = j.get_mut((row, k)) {
            *x = w;
        }
    }
    (r, j)
}
