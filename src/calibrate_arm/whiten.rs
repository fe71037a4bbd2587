//! The measurements' noise model (generalised least squares). A frame's residuals are not
//! independent: the joints jitter anew in every frame, and a joint's error moves every
//! corner (and every jaw outline point) of that frame together. Each frame's residuals r
//! have the covariance C = D + U U^T, D the registration noise on each row and U the frame's
//! Jacobian in the true joint angles times the joints' jitter; the fit minimises r^T C^-1 r,
//! each frame's rows turned into unit-variance ones by a matrix W with W^T W = C^-1
//! (Woodbury: with x = D^-1/2 r and D^-1/2 U = Q S V^T, W r = x + Q (diag(1/sqrt(1+s^2)) - I)
//! Q^T x). Pure.

use super::model::{ArmModelFixed, ArmParams, View};
use crate::config::NoiseModel;
use nalgebra::{DMatrix, DVector};

/// A frame's rows as the noise model weighs them: the board's pixel residuals, then the
/// jaw outline points' distances, each finger's points weighed together as its four numbers.
pub fn frame_rows(model: &ArmModelFixed, p: &ArmParams, view: &View, out: &mut Vec<f64>) {
    model.residuals(p, view, out);
    model.jaw_rows(p, view, Some(1.0), out);
}

/// One frame's whitening.
#[derive(Debug, Clone)]
struct FrameWeight {
    /// 1 / the noise of each row.
    inv_sd: DVector<f64>,
    /// Orthonormal basis of the joint jitter's directions (in units of the row noise).
    basis: DMatrix<f64>,
    /// 1/sqrt(1 + s^2) - 1 for each basis direction.
    shrink: DVector<f64>,
}

impl FrameWeight {
    fn apply(&self, rows: &[f64]) -> DVector<f64> {
        let x = DVector::from_row_slice(rows).component_mul(&self.inv_sd);
        if x.len() != self.inv_sd.len() {
            return x;
        }
        let c = self.basis.tr_mul(&x).component_mul(&self.shrink);
        x + &self.basis * c
    }
}

/// The whitening of every frame of a fit, built at one set of parameters.
#[derive(Debug, Clone)]
pub struct Whitener {
    frames: Vec<FrameWeight>,
}

impl Whitener {
    /// The weights of `views` with the joints' Jacobians taken at `p`.
    pub fn new(model: &ArmModelFixed, p: &ArmParams, views: &[View], noise: &NoiseModel) -> Self {
        let frames = views
            .iter()
            .map(|v| frame_weight(model, p, v, noise))
            .collect();
        Whitener { frames }
    }

    /// Every frame's whitened rows under `p`, stacked.
    pub fn residuals(&self, model: &ArmModelFixed, p: &ArmParams, views: &[View]) -> DVector<f64> {
        let mut out = Vec::new();
        let mut rows = Vec::new();
        for (v, w) in views.iter().zip(&self.frames) {
            rows.clear();
            frame_rows(model, p, v, &mut rows);
            out.extend(w.apply(&rows).iter().copied());
        }
        DVector::from_vec(out)
    }
}

/// A frame's rows' derivatives in the true joint angles q1..q5 (rows x 5): the servo angle
/// turned, over what it turns the joint by (direction times gain).
fn joint_jacobian(model: &ArmModelFixed, p: &ArmParams, view: &View) -> DMatrix<f64> {
    let mut base = Vec::new();
    frame_rows(model, p, view, &mut base);
    let mut j = DMatrix::zeros(base.len(), 5);
    let h = 1e-3;
    for k in 0..5 {
        let turned = |by: f64| {
            let mut v = view.clone();
            if let Some(s) = v.servo_deg.get_mut(k) {
                *s += by;
            }
            let mut out = Vec::with_capacity(base.len());
            frame_rows(model, p, &v, &mut out);
            out
        };
        let (up, down) = (turned(h), turned(-h));
        let per =
            model.direction.get(k).copied().unwrap_or(1.0) * p.gain.get(k).copied().unwrap_or(1.0);
        if up.len() != base.len() || down.len() != base.len() || per.abs() < 1e-9 {
            continue;
        }
        for (row, (a, b)) in up.iter().zip(&down).enumerate() {
            if let Some(x) = j.get_mut((row, k)) {
                *x = (a - b) / (2.0 * h * per);
            }
        }
    }
    j
}

fn frame_weight(
    model: &ArmModelFixed,
    p: &ArmParams,
    view: &View,
    noise: &NoiseModel,
) -> FrameWeight {
    let board_rows = model.board_points.len() * 2;
    let mut rows = Vec::new();
    frame_rows(model, p, view, &mut rows);
    let inv_sd = DVector::from_iterator(
        rows.len(),
        (0..rows.len()).map(|i| {
            1.0 / if i < board_rows {
                noise.registration_px
            } else {
                noise.jaw_px
            }
        }),
    );
    let mut u = joint_jacobian(model, p, view) * noise.joint_deg;
    for (mut row, s) in u.row_iter_mut().zip(inv_sd.iter()) {
        row *= *s;
    }
    let svd = u.svd(true, false);
    let basis = svd.u.unwrap_or_else(|| DMatrix::zeros(rows.len(), 0));
    let shrink = svd
        .singular_values
        .map(|s| 1.0 / (1.0 + s * s).sqrt() - 1.0);
    FrameWeight {
        inv_sd,
        basis,
        shrink,
    }
}
