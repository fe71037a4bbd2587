//! Levenberg–Marquardt identification of the arm's parameters from board views, with what a
//! fit needs to be trusted: each parameter's standard deviation, the condition number of the
//! (column-scaled) identification Jacobian, and the parameters the views cannot tell apart,
//! left out and named rather than fitted to noise.

use super::model::{ArmModelFixed, ArmParams, Param, View};
use super::prior::{self, Prior, Sigmas};
use super::whiten::Whitener;
use crate::config::{NoiseModel, SteerPrior, Tolerance};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// How the fit runs and when a parameter counts as unobservable.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    pub max_iterations: usize,
    /// A singular value of the scaled Jacobian below this fraction of the largest marks a
    /// direction the views do not see; the parameter leading it is left out, ratio.
    pub min_singular_ratio: f64,
    /// Hold the fit near the start (the running fit that steers the views); `None` for a fit
    /// that stands on the views alone and names what they cannot see.
    pub prior: Option<SteerPrior>,
    /// Weigh each frame by the noise model (generalised least squares): the sigmas then come
    /// from it, raised by the chi-square per degree of freedom when that is above one.
    pub noise: Option<NoiseModel>,
    /// Hold everything but the joint offsets within the arm's tolerances (a prior the
    /// reported fit may stand on; the steering prior, when given, comes first).
    pub tolerance: Option<Tolerance>,
}

/// One estimated parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    pub param: Param,
    pub value: f64,
    /// Standard deviation, in the parameter's unit.
    pub sigma: f64,
    /// The prior holds it more than the views do (its sigma above half the prior's).
    pub from_prior: bool,
}

/// A parameter left out of the fit, and the ones it cannot be told from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unobservable {
    pub param: Param,
    pub confounded_with: Vec<Param>,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub params: ArmParams,
    pub estimates: Vec<Estimate>,
    pub unobservable: Vec<Unobservable>,
    /// RMS of the pixel residuals with the starting parameters and the fitted ones, px.
    pub rms_before_px: f64,
    pub rms_after_px: f64,
    /// RMS distance of the measured jaw outline points from the predicted outlines, before
    /// and after, px; `None` when the jaws were not measured.
    pub jaw_rms_px: Option<[f64; 2]>,
    pub condition_number: f64,
    pub iterations: usize,
    /// The estimates' covariance (their order, their units), `None` when singular.
    pub covariance: Option<DMatrix<f64>>,
    /// With the noise model: the weighed residual's chi-square per degree of freedom (near
    /// one when the model explains the views down to their noise).
    pub chi2_per_dof: Option<f64>,
}

/// All residuals of `views` under `p`: the board's pixels, then the jaws' (weighed) where
/// they were measured.
pub fn residuals(model: &ArmModelFixed, p: &ArmParams, views: &[View]) -> DVector<f64> {
    let mut out = Vec::with_capacity(views.len() * model.board_points.len() * 2);
    for v in views {
        model.residuals(p, v, &mut out);
    }
    for v in views {
        model.jaw_residuals(p, v, true, &mut out);
    }
    DVector::from_vec(out)
}

/// The board's pixel residuals of `views` under `p` (what the residuals in px report).
pub fn board_residuals(model: &ArmModelFixed, p: &ArmParams, views: &[View]) -> DVector<f64> {
    let mut out = Vec::with_capacity(views.len() * model.board_points.len() * 2);
    for v in views {
        model.residuals(p, v, &mut out);
    }
    DVector::from_vec(out)
}

/// The jaw outline points' distances from the predicted outlines under `p`, px; `None`
/// when no view measured the jaws.
pub fn jaw_rms(model: &ArmModelFixed, p: &ArmParams, views: &[View]) -> Option<f64> {
    let mut out = Vec::new();
    for v in views {
        model.jaw_residuals(p, v, false, &mut out);
    }
    (!out.is_empty()).then(|| rms(&DVector::from_vec(out)))
}

/// RMS of a residual vector (per scalar, px).
pub fn rms(r: &DVector<f64>) -> f64 {
    if r.is_empty() {
        0.0
    } else {
        (r.norm_squared() / r.len() as f64).sqrt()
    }
}

/// Central-difference Jacobian of `f` in `params` at `p` (each parameter's own step).
pub(super) fn central_difference(
    p: &ArmParams,
    params: &[Param],
    f: impl Fn(&ArmParams) -> DVector<f64>,
) -> DMatrix<f64> {
    let m = f(p).len();
    let mut j = DMatrix::zeros(m, params.len());
    for (k, &param) in params.iter().enumerate() {
        let h = param.step();
        let mut up = p.clone();
        up.set(param, p.get(param) + h);
        let mut down = p.clone();
        down.set(param, p.get(param) - h);
        j.set_column(k, &((f(&up) - f(&down)) / (2.0 * h)));
    }
    j
}

/// Central-difference Jacobian of the residuals in `params`.
fn jacobian(
    model: &ArmModelFixed,
    p: &ArmParams,
    params: &[Param],
    views: &[View],
) -> DMatrix<f64> {
    central_difference(p, params, |q| residuals(model, q, views))
}

/// The Jacobian with unit-norm columns (zero columns stay zero) and the norms.
fn scaled(j: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let mut s = j.clone();
    let mut norms = Vec::with_capacity(j.ncols());
    for mut c in s.column_iter_mut() {
        let n = c.norm();
        if n > 0.0 {
            c /= n;
        }
        norms.push(n);
    }
    (s, norms)
}

/// Largest over smallest singular value of the column-scaled Jacobian (infinite when it is
/// rank-deficient).
pub fn condition_number(j: &DMatrix<f64>) -> f64 {
    let (s, _) = scaled(j);
    let sv = s.singular_values();
    let max = sv.max();
    let min = sv.min();
    if min <= 0.0 { f64::INFINITY } else { max / min }
}

/// The condition number of the identification Jacobian of `params` at `p` over `views`.
pub fn observability(
    model: &ArmModelFixed,
    p: &ArmParams,
    params: &[Param],
    views: &[View],
) -> f64 {
    condition_number(&jacobian(model, p, params, views))
}

/// Leaves out, one at a time, the parameter that leads the weakest direction while that
/// direction is below `min_ratio` of the strongest; `jacobian` gives the (prior-augmented)
/// Jacobian of the parameters kept.
fn observable_subset(
    jacobian: impl Fn(&[Param]) -> DMatrix<f64>,
    params: &[Param],
    min_ratio: f64,
) -> (Vec<Param>, Vec<Unobservable>) {
    let mut kept = params.to_vec();
    let mut left_out = Vec::new();
    while !kept.is_empty() {
        let j = jacobian(&kept);
        let (s, norms) = scaled(&j);
        // A parameter that moves no pixel at all.
        if let Some(k) = norms.iter().position(|n| *n < 1e-9) {
            left_out.push(Unobservable {
                param: kept.remove(k),
                confounded_with: Vec::new(),
            });
            continue;
        }
        let svd = s.svd(false, true);
        let Some(v_t) = svd.v_t else { break };
        let sv = &svd.singular_values;
        let max = sv.max();
        let Some((weakest, &smallest)) = sv.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))
        else {
            break;
        };
        if smallest >= min_ratio * max {
            break;
        }
        let direction = v_t.row(weakest);
        let Some(lead) = to_leave_out(&kept, direction.iter().copied()) else {
            break;
        };
        let partners: Vec<Param> = direction
            .iter()
            .enumerate()
            .filter(|(k, c)| *k != lead && c.abs() > 0.2)
            .filter_map(|(k, _)| kept.get(k).copied())
            .collect();
        left_out.push(Unobservable {
            param: kept.remove(lead),
            confounded_with: partners,
        });
    }
    (kept, left_out)
}

/// The residuals the fit minimises: the views' (pixels, or with the noise model each
/// frame's whitened rows), then the prior's rows if any.
struct Objective<'a> {
    model: &'a ArmModelFixed,
    start: &'a ArmParams,
    views: &'a [View],
    prior: Option<Prior>,
    whitener: Option<Whitener>,
}

impl Objective<'_> {
    fn data(&self, p: &ArmParams) -> DVector<f64> {
        match &self.whitener {
            Some(w) => w.residuals(self.model, p, self.views),
            None => residuals(self.model, p, self.views),
        }
    }

    /// Central-difference Jacobian of [`Objective::data`].
    fn data_jacobian(&self, p: &ArmParams, params: &[Param]) -> DMatrix<f64> {
        central_difference(p, params, |q| self.data(q))
    }

    fn residuals(&self, p: &ArmParams, params: &[Param]) -> DVector<f64> {
        let r = self.data(p);
        match &self.prior {
            None => r,
            Some(prior) => stack(&r, &prior::rows(prior, self.start, p, params).0),
        }
    }

    fn with_prior_rows(&self, j: DMatrix<f64>, p: &ArmParams, params: &[Param]) -> DMatrix<f64> {
        match &self.prior {
            None => j,
            Some(prior) => {
                let rows = prior::rows(prior, self.start, p, params).1;
                let mut out = DMatrix::zeros(j.nrows() + rows.nrows(), j.ncols());
                out.rows_mut(0, j.nrows()).copy_from(&j);
                out.rows_mut(j.nrows(), rows.nrows()).copy_from(&rows);
                out
            }
        }
    }

    fn jacobian(&self, p: &ArmParams, params: &[Param]) -> DMatrix<f64> {
        self.with_prior_rows(self.data_jacobian(p, params), p, params)
    }
}

fn stack(a: &DVector<f64>, b: &DVector<f64>) -> DVector<f64> {
    DVector::from_iterator(a.len() + b.len(), a.iter().chain(b.iter()).copied())
}

/// Which parameter of a weak direction (its components over `kept`) is left out: of those
/// that take a large share of it, the one the calibration needs least. A joint offset is
/// what the arm is calibrated for, so a bracket angle that turns the camera as the wrist
/// pitch does is left as drawn, and the offset fitted, rather than the other way round.
fn to_leave_out(kept: &[Param], direction: impl Iterator<Item = f64>) -> Option<usize> {
    let c: Vec<f64> = direction.map(f64::abs).collect();
    let max = c.iter().copied().fold(0.0, f64::max);
    c.iter()
        .enumerate()
        .filter(|(_, v)| **v >= 0.5 * max)
        .filter_map(|(k, v)| kept.get(k).map(|p| (k, need(*p), *v)))
        .min_by(|a, b| a.1.cmp(&b.1).then(b.2.total_cmp(&a.2)))
        .map(|(k, _, _)| k)
}

/// How much the calibration needs a parameter: joint offsets most, the bracket least.
fn need(p: Param) -> u8 {
    match p {
        Param::Mount(_) => 0,
        Param::LinkA(_) | Param::LinkD(_) | Param::Alpha(_) => 1,
        Param::Compliance => 2,
        Param::HalfPlay(_) => 3,
        Param::Gain(_) => 4,
        Param::Offset(_) => 5,
    }
}

/// Fits `params` (starting from `start`) to the views by Levenberg–Marquardt. With a prior
/// every parameter is kept (the prior pins what the views do not see).
pub fn fit(
    model: &ArmModelFixed,
    start: &ArmParams,
    params: &[Param],
    views: &[View],
    settings: &FitSettings,
) -> Fit {
    if views.iter().all(|v| v.jaws.is_empty()) {
        return fit_from(model, start, start, params, views, settings);
    }
    // Far from the truth the jaws' outlines can hold the fit in a wrong valley (a finger's
    // tip matched to its side): the board alone first, then everything from there.
    let board_only: Vec<View> = views
        .iter()
        .map(|v| View {
            jaws: Vec::new(),
            ..v.clone()
        })
        .collect();
    let first = fit_from(model, start, start, params, &board_only, settings);
    fit_from(model, start, &first.params, params, views, settings)
}

/// The prior a fit runs with, in the residuals' unit: the steering prior first, then the
/// tolerances; with the noise model one sigma weighs one (the rows are whitened).
fn prior_of(settings: &FitSettings, per_view: f64) -> Option<Prior> {
    let whitened = settings.noise.is_some();
    if let Some(steer) = &settings.prior {
        return Some(Prior {
            sigmas: Sigmas::steer(steer),
            weight: if whitened {
                1.0
            } else {
                prior::steer_weight(steer, per_view)
            },
        });
    }
    settings.tolerance.as_ref().map(|t| Prior {
        sigmas: Sigmas::tolerance(t),
        weight: if whitened {
            1.0
        } else {
            (per_view / 6.0).max(1.0).sqrt()
        },
    })
}

/// [`fit`] from `from`, reported against `start` (its residual before, its prior). With the
/// noise model the weights are taken at `from`, then once more at the fit.
fn fit_from(
    model: &ArmModelFixed,
    start: &ArmParams,
    from: &ArmParams,
    params: &[Param],
    views: &[View],
    settings: &FitSettings,
) -> Fit {
    let first = fit_pass(model, start, from, params, views, settings);
    if settings.noise.is_none() {
        return first;
    }
    let second = fit_pass(model, start, &first.params, params, views, settings);
    Fit {
        iterations: first.iterations + second.iterations,
        ..second
    }
}

fn fit_pass(
    model: &ArmModelFixed,
    start: &ArmParams,
    from: &ArmParams,
    params: &[Param],
    views: &[View],
    settings: &FitSettings,
) -> Fit {
    let r0 = board_residuals(model, start, views);
    let per_view = r0.len() as f64 / views.len().max(1) as f64;
    let objective = Objective {
        model,
        start,
        views,
        prior: prior_of(settings, per_view),
        whitener: settings
            .noise
            .as_ref()
            .map(|n| Whitener::new(model, from, views, n)),
    };
    let (kept, unobservable) = match settings.prior {
        Some(_) => (params.to_vec(), Vec::new()),
        None => observable_subset(
            |kept| objective.jacobian(from, kept),
            params,
            settings.min_singular_ratio,
        ),
    };
    let mut p = from.clone();
    let mut cost = objective.residuals(&p, &kept).norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..settings.max_iterations {
        iterations += 1;
        let j = objective.jacobian(&p, &kept);
        let r = objective.residuals(&p, &kept);
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..10 {
            let damping = jtj.diagonal().map(|d| lambda * d.max(1e-12));
            let a = &jtj + DMatrix::from_diagonal(&damping);
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = p.clone();
            for (param, d) in kept.iter().zip(step.iter()) {
                trial.set(*param, p.get(*param) + d);
            }
            let c = objective.residuals(&trial, &kept).norm_squared();
            if c < cost {
                let relative = (cost - c) / cost.max(1e-300);
                p = trial;
                cost = c;
                lambda = (lambda / 10.0).max(1e-12);
                improved = relative > 1e-12;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let data_j = objective.data_jacobian(&p, &kept);
    let (covariance, chi2_per_dof) = match settings.noise {
        Some(_) => {
            // Whitened: the covariance is the inverse information (prior rows included),
            // raised by the chi-square per degree of freedom when the views scatter more
            // than the noise model says.
            let j = objective.with_prior_rows(data_j.clone(), &p, &kept);
            let r = objective.residuals(&p, &kept);
            let numbers: f64 = views.iter().map(ArmModelFixed::numbers).sum::<f64>()
                + (r.len() - objective.data(&p).len()) as f64;
            let dof = (numbers - kept.len() as f64).max(1.0);
            let chi2 = r.norm_squared() / dof;
            let cov = (j.transpose() * &j)
                .try_inverse()
                .map(|c| c * chi2.max(1.0));
            (cov, Some(chi2))
        }
        None => {
            let r = residuals(model, &p, views);
            let dof = r.len().saturating_sub(kept.len()).max(1);
            // A view's residuals are not independent: they all come from one registered
            // pose (six numbers). The variance is scaled up by the residuals per pose
            // number, so the sigmas count views, not corners (the jaw rows are weighed to
            // match).
            let per_number = model.board_points.len() as f64 * 2.0 / 6.0;
            let variance = r.norm_squared() / dof as f64 * per_number.max(1.0);
            (
                (data_j.transpose() * &data_j)
                    .try_inverse()
                    .map(|c| c * variance),
                None,
            )
        }
    };
    let sigmas = objective.prior.as_ref().map(|pr| pr.sigmas.clone());
    let estimates = kept
        .iter()
        .enumerate()
        .map(|(k, &param)| {
            let sigma = covariance
                .as_ref()
                .and_then(|c| c.get((k, k)).copied())
                .map_or(f64::INFINITY, |c| c.max(0.0).sqrt());
            // What the noise model does not carry (a registration bias common to every
            // view) puts a floor under a joint offset's sigma.
            let sigma = match (param, &settings.noise) {
                (Param::Offset(_), Some(n)) => sigma.hypot(n.offset_floor_deg),
                _ => sigma,
            };
            Estimate {
                param,
                value: p.get(param),
                sigma,
                from_prior: sigmas
                    .as_ref()
                    .and_then(|s| s.of(param))
                    .is_some_and(|s| sigma > 0.5 * s),
            }
        })
        .collect();
    let rms_after_px = rms(&board_residuals(model, &p, views));
    let jaw_rms_px = jaw_rms(model, start, views)
        .zip(jaw_rms(model, &p, views))
        .map(|(a, b)| [a, b]);
    Fit {
        params: p,
        estimates,
        unobservable,
        rms_before_px: rms(&r0),
        rms_after_px,
        jaw_rms_px,
        condition_number: condition_number(&data_j),
        iterations,
        covariance,
        chi2_per_dof,
    }
}
