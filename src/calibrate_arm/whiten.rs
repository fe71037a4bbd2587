//! The measurements' noise model (generalised least squares). A frame's residuals are not
//! independent: the joints jitter anew in every frame, and a joint's error moves every
//! corner (and every jaw outline point) of that frame together; what a view's frames share
//! (the registration's own bias at that pose) moves them all alike. Each view's residuals r
//! (its frames' stacked) have the covariance C = D + U U^T, D the registration noise on each
//! row and U the frames' Jacobians in the true joint angles times the joints' jitter (one
//! block a frame) and times the view's shared error; the fit minimises r^T C^-1 r, each
//! view's rows turned into unit-variance ones by a matrix W with W^T W = C^-1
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

/// One view's whitening (its frames' rows stacked).
#[derive(Debug, Clone)]
struct ViewWeight {
    /// The view's frames, as indices into the fit's views.
    frames: std::ops::Range<usize>,
    /// 1 / the noise of each row.
    inv_sd: DVector<f64>,
    /// Orthonormal basis of the joints' error directions (in units of the row noise).
    basis: DMatrix<f64>,
    /// 1/sqrt(1 + s^2) - 1 for each basis direction.
    shrink: DVector<f64>,
}

impl ViewWeight {
    fn apply(&self, rows: &[f64]) -> DVector<f64> {
        let x = DVector::from_row_slice(rows);
        if x.len() != self.inv_sd.len() {
            return x;
        }
        let x = x.component_mul(&self.inv_sd);
        let c = self.basis.tr_mul(&x).component_mul(&self.shrink);
        x + &self.basis * c
    }
}

/// The whitening of every view of a fit, built at one set of parameters.
#[derive(Debug, Clone)]
pub struct Whitener {
    views: Vec<ViewWeight>,
}

impl Whitener {
    /// The weights of `views` with the joints' Jacobians taken at `p`. Consecutive frames
    /// with the same servo angles and approach are one view: what stays the same between
    /// them (`noise.view_joint_deg`) is shared by their rows.
    pub fn new(model: &ArmModelFixed, p: &ArmParams, views: &[View], noise: &NoiseModel) -> Self {
        let mut groups = Vec::new();
        let mut start = 0;
        for k in 1..=views.len() {
            let same = match (views.get(k), views.get(start)) {
                (Some(a), Some(b)) => a.servo_deg == b.servo_deg && a.approach == b.approach,
                _ => false,
            };
            if !same {
                groups.push(start..k);
                start = k;
            }
        }
        let views = groups
            .into_iter()
            .map(|g| view_weight(model, p, views, g, noise))
            .collect();
        Whitener { views }
    }

    /// Every view's whitened rows under `p`, stacked.
    pub fn residuals(&self, model: &ArmModelFixed, p: &ArmParams, views: &[View]) -> DVector<f64> {
        let mut out = Vec::new();
        let mut rows = Vec::new();
        for w in &self.views {
            rows.clear();
            for v in views.get(w.frames.clone()).unwrap_or_default() {
                frame_rows(model, p, v, &mut rows);
            }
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

fn view_weight(
    model: &ArmModelFixed,
    p: &ArmParams,
    views: &[View],
    frames: std::ops::Range<usize>,
    noise: &NoiseModel,
) -> ViewWeight {
    let board_rows = model.board_points.len() * 2;
    let group = views.get(frames.clone()).unwrap_or_default();
    let mut sd = Vec::new();
    let jacobians: Vec<DMatrix<f64>> = group.iter().map(|v| joint_jacobian(model, p, v)).collect();
    for j in &jacobians {
        sd.extend((0..j.nrows()).map(|i| {
            if i < board_rows {
                noise.registration_px
            } else {
                noise.jaw_px
            }
        }));
    }
    let m = sd.len();
    let n = jacobians.len();
    // Each frame's own jitter (five columns a frame), then the view's shared error.
    let mut u = DMatrix::zeros(m, 5 * n + 5);
    let mut row = 0;
    for (f, j) in jacobians.iter().enumerate() {
        let rows = j.nrows();
        u.view_mut((row, 5 * f), (rows, 5))
            .copy_from(&(j * noise.joint_deg));
        u.view_mut((row, 5 * n), (rows, 5))
            .copy_from(&(j * noise.view_joint_deg));
        row += rows;
    }
    let inv_sd = DVector::from_iterator(m, sd.iter().map(|s| 1.0 / s));
    for (mut r, s) in u.row_iter_mut().zip(inv_sd.iter()) {
        r *= *s;
    }
    let svd = u.svd(true, false);
    let basis = svd.u.unwrap_or_else(|| DMatrix::zeros(m, 0));
    let shrink = svd
        .singular_values
        .map(|s| 1.0 / (1.0 + s * s).sqrt() - 1.0);
    ViewWeight {
        frames,
        inv_sd,
        basis,
        shrink,
    }
}
