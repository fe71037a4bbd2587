//! The steering prior: the running fit that chooses each next view is held near the config's
//! values (a maximum a posteriori fit), so that a handful of views cannot send it, and the
//! next view, astray. The reported fit never uses it: it must stand on the views alone.

use super::model::{ArmParams, Param};
use crate::config::SteerPrior;
use nalgebra::{DMatrix, DVector};

/// One prior standard deviation per parameter, in the parameter's unit.
pub fn sigma(prior: &SteerPrior, param: Param) -> f64 {
    match param {
        Param::Offset(_) => prior.offset_deg,
        Param::Gain(_) => prior.gain,
        Param::HalfPlay(_) => prior.half_play_deg,
        Param::Compliance => prior.compliance_deg_per_kg_m,
        Param::LinkA(_) => prior.a_mm,
        Param::Mount(i) if i < 3 => prior.mount_mm,
        Param::Mount(_) => prior.mount_deg,
    }
}

/// The weight that turns "one prior sigma" into pixels: a view's `per_view` residuals come
/// from one registered pose (six numbers), so one sigma weighs as the pixel noise over the
/// view's six numbers.
fn weight(prior: &SteerPrior, per_view: f64) -> f64 {
    prior.pixel_noise_px * (per_view / 6.0).max(1.0).sqrt()
}

/// The prior's residual rows: each parameter's distance from `start` in its sigmas, weighed.
pub fn residuals(
    prior: &SteerPrior,
    per_view: f64,
    start: &ArmParams,
    p: &ArmParams,
    params: &[Param],
) -> DVector<f64> {
    let w = weight(prior, per_view);
    DVector::from_iterator(
        params.len(),
        params
            .iter()
            .map(|&k| w * (p.get(k) - start.get(k)) / sigma(prior, k)),
    )
}

/// The prior rows' Jacobian: diagonal.
pub fn jacobian(prior: &SteerPrior, per_view: f64, params: &[Param]) -> DMatrix<f64> {
    let w = weight(prior, per_view);
    DMatrix::from_diagonal(&DVector::from_iterator(
        params.len(),
        params.iter().map(|&k| w / sigma(prior, k)),
    ))
}
