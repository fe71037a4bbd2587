//! Choosing the view poses: candidates around the survey pose that keep the whole board in
//! the image, picked greedily for the information they add about the parameters (D-optimal:
//! the largest gain in log det of the scaled information matrix). `next_view` picks one at a
//! time with the fit so far (the calibration run); `choose` picks a whole set up front with
//! one model and orders it for a short path (synthetic tests). Pure: the model and the
//! numbers in, joint angles out.

use super::model::{ArmModelFixed, ArmParams, Param, View};
use crate::joint::ArmJointsDeg;
use nalgebra::{DMatrix, DVector, Point3};

/// What a view must satisfy and where candidates are sought.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewSettings {
    /// Views to choose (fitted plus held out).
    pub count: usize,
    /// Candidates spread around the centre pose, count.
    pub candidates: usize,
    /// Half-width of the spread of q1..q4 around the centre pose, deg.
    pub span_deg: [f64; 4],
    /// Half-width of the spread of the wrist roll (q5) around the centre pose, deg: turning
    /// the jaws about the roll axis shows where that axis is in the camera (with the jaws).
    pub roll_span_deg: f64,
    /// Every board outline point this far inside the image, px.
    pub margin_px: f64,
    /// Image width and height, px.
    pub image_px: [f64; 2],
    /// Soft limits of q1..q5, deg.
    pub limits_deg: [(f64, f64); 5],
    /// Aim each candidate: its base and wrist pitch turned so that the board's centre is at
    /// the image centre, then spread by `span_deg[0]` and `span_deg[3]` around that; the
    /// shoulder and elbow still spread by `span_deg[1..3]` around the centre pose. Far more
    /// shoulder and elbow range then keeps the board in view.
    pub aim: bool,
}

/// The typical size of each parameter's error: the information matrix is scaled by it, so
/// that a degree, a percent of gain and a millimetre weigh alike.
fn typical(p: Param) -> f64 {
    match p {
        Param::Gain(_) => 0.02,
        Param::Compliance => 20.0,
        _ => 1.0,
    }
}

/// `n`-th point of the Halton sequence in base `base`, in [0, 1).
fn halton(mut n: usize, base: usize) -> f64 {
    let mut f = 1.0;
    let mut r = 0.0;
    while n > 0 {
        f /= base as f64;
        r += f * (n % base) as f64;
        n /= base;
    }
    r
}

/// Candidate joint poses around `centre` (q5 kept), the centre first. With `s.aim`, each
/// candidate's shoulder and elbow are spread first, `aim` turns its base and wrist pitch to
/// look at the board, and the spread of those two is added after.
pub fn candidates(
    centre: &ArmJointsDeg,
    s: &ViewSettings,
    aim: &dyn Fn(&ArmJointsDeg) -> ArmJointsDeg,
) -> Vec<ArmJointsDeg> {
    const BASES: [usize; 4] = [2, 3, 5, 7];
    let mut out = vec![*centre];
    for n in 1..s.candidates {
        let spread: Vec<f64> = BASES
            .iter()
            .zip(s.span_deg)
            .map(|(&base, span)| span * (2.0 * halton(n, base) - 1.0))
            .collect();
        let mut q = *centre;
        if s.aim {
            for k in [1, 2] {
                if let (Some(qi), Some(d)) = (q.get_mut(k), spread.get(k)) {
                    *qi += d;
                }
            }
            q = aim(&q);
            for k in [0, 3] {
                if let (Some(qi), Some(d)) = (q.get_mut(k), spread.get(k)) {
                    *qi += d;
                }
            }
        } else {
            for (qi, d) in q.iter_mut().zip(&spread) {
                *qi += d;
            }
        }
        if let Some(roll) = q.get_mut(4) {
            *roll += s.roll_span_deg * (2.0 * halton(n, 11) - 1.0);
        }
        out.push(q.map(|v| v.round()));
    }
    out
}

/// `q` with its base (q1) and wrist pitch (q4) turned so that the model at `p` sees `target`
/// (robot frame, mm) at the image centre: a few Newton steps on the two pixel coordinates,
/// with finite differences wide enough for servo angles rounded to whole degrees. A pose
/// that cannot see it (behind the camera) comes back as it went in.
pub fn aim_at(
    model: &ArmModelFixed,
    p: &ArmParams,
    q: &ArmJointsDeg,
    target: &Point3<f64>,
    servo_of: &dyn Fn(&ArmJointsDeg) -> [f64; 5],
) -> ArmJointsDeg {
    const H_DEG: f64 = 2.0;
    const MAX_STEP_DEG: f64 = 20.0;
    let [_, _, cx, cy] = model.pinhole;
    let error = |q: &ArmJointsDeg| -> Option<[f64; 2]> {
        let c = model.camera_to_robot(p, &servo_of(q), &[0.0; 5]).inverse() * target;
        (c.z > 1.0).then(|| {
            let [u, v] = model.pixel(&c);
            [u - cx, v - cy]
        })
    };
    let mut at = *q;
    for _ in 0..4 {
        let Some(e) = error(&at) else { return *q };
        let mut cols = [[0.0; 2]; 2];
        for (col, k) in cols.iter_mut().zip([0usize, 3]) {
            let mut up = at;
            let mut down = at;
            if let (Some(u), Some(d)) = (up.get_mut(k), down.get_mut(k)) {
                *u += H_DEG;
                *d -= H_DEG;
            }
            let (Some(eu), Some(ed)) = (error(&up), error(&down)) else {
                return *q;
            };
            *col = [
                (eu[0] - ed[0]) / (2.0 * H_DEG),
                (eu[1] - ed[1]) / (2.0 * H_DEG),
            ];
        }
        let [[a, c], [b, d]] = cols;
        let det = a * d - b * c;
        if det.abs() < 1e-9 {
            return *q;
        }
        let d1 = (-(d * e[0]) + b * e[1]) / det;
        let d4 = (c * e[0] - a * e[1]) / det;
        if let Some(v) = at.get_mut(0) {
            *v += d1.clamp(-MAX_STEP_DEG, MAX_STEP_DEG);
        }
        if let Some(v) = at.get_mut(3) {
            *v += d4.clamp(-MAX_STEP_DEG, MAX_STEP_DEG);
        }
    }
    at
}

/// The board's centre (the mean of the points the fit compares), robot frame, mm.
fn board_centre(model: &ArmModelFixed) -> Point3<f64> {
    let n = model.board_points.len().max(1) as f64;
    let sum = model
        .board_points
        .iter()
        .fold(nalgebra::Vector3::zeros(), |acc, b| acc + b.coords);
    model.board_to_robot * Point3::from(sum / n)
}

/// Whether the board outline (the corners of `outline`, board frame) is in view with the
/// margin, predicted by the model at `p`.
pub(super) fn sees_board(
    model: &ArmModelFixed,
    p: &ArmParams,
    servo: &[f64; 5],
    outline: &[Point3<f64>],
    s: &ViewSettings,
) -> bool {
    let pose = model.board_in_camera(p, servo, &[0.0; 5]);
    outline.iter().all(|b| {
        let c = pose * b;
        let [u, v] = model.pixel(&c);
        c.z > 0.0
            && u >= s.margin_px
            && v >= s.margin_px
            && u <= s.image_px[0] - s.margin_px
            && v <= s.image_px[1] - s.margin_px
    })
}

fn within_limits(q: &ArmJointsDeg, s: &ViewSettings) -> bool {
    q.iter()
        .zip(s.limits_deg)
        .all(|(v, (lo, hi))| (lo..=hi).contains(v))
}

/// The scaled Jacobian block of one view (rows: its residuals, columns: `params`).
fn block(model: &ArmModelFixed, p: &ArmParams, params: &[Param], servo: &[f64; 5]) -> DMatrix<f64> {
    let view = View {
        servo_deg: *servo,
        approach: [0.0; 5],
        board_in_camera: model.board_in_camera(p, servo, &[0.0; 5]),
        jaws: Vec::new(),
    };
    let mut base = Vec::new();
    model.residuals(p, &view, &mut base);
    let mut j = DMatrix::zeros(base.len(), params.len());
    for (k, &param) in params.iter().enumerate() {
        let h = param.step();
        let mut moved = p.clone();
        moved.set(param, p.get(param) + h);
        let mut r = Vec::with_capacity(base.len());
        model.residuals(&moved, &view, &mut r);
        let scale = typical(param) / h;
        let column: Vec<f64> = r.iter().zip(&base).map(|(a, b)| (a - b) * scale).collect();
        j.set_column(k, &DVector::from_vec(column));
    }
    j
}

fn log_det(m: &DMatrix<f64>) -> f64 {
    let a = m + DMatrix::identity(m.nrows(), m.ncols()) * 1e-6;
    a.cholesky().map_or(f64::NEG_INFINITY, |c| {
        c.l().diagonal().iter().map(|d| 2.0 * d.ln()).sum()
    })
}

/// A chosen view pose; a held-out one checks the fit instead of entering it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewPose {
    pub joints_deg: ArmJointsDeg,
    pub held_out: bool,
}

/// Up to `s.count` view poses: the centre, then each candidate that adds the most
/// information about `params`; the last `held_out` chosen are held out; all ordered for a
/// short path from the centre. `servo_of` maps joint angles to the servo angles the arm
/// would be sent (offsets and rounding).
#[allow(clippy::too_many_arguments)]
pub fn choose(
    model: &ArmModelFixed,
    p: &ArmParams,
    params: &[Param],
    centre: &ArmJointsDeg,
    outline: &[Point3<f64>],
    s: &ViewSettings,
    servo_of: &dyn Fn(&ArmJointsDeg) -> [f64; 5],
    held_out: usize,
) -> Vec<ViewPose> {
    // The play shows only in how a view is approached, which the poses do not choose.
    let params: Vec<Param> = params
        .iter()
        .copied()
        .filter(|p| !matches!(p, Param::HalfPlay(_)))
        .collect();
    let params = params.as_slice();
    let target = board_centre(model);
    let aim = |q: &ArmJointsDeg| aim_at(model, p, q, &target, servo_of);
    let pool: Vec<(ArmJointsDeg, DMatrix<f64>)> = candidates(centre, s, &aim)
        .into_iter()
        .filter(|q| within_limits(q, s))
        .filter(|q| sees_board(model, p, &servo_of(q), outline, s))
        .map(|q| {
            let j = block(model, p, params, &servo_of(&q));
            (q, j.transpose() * j)
        })
        .collect();
    let n = params.len();
    let mut info = DMatrix::zeros(n, n);
    let mut chosen: Vec<usize> = Vec::new();
    while chosen.len() < s.count {
        let best = pool
            .iter()
            .enumerate()
            .filter(|(i, _)| !chosen.contains(i))
            .map(|(i, (_, jtj))| (i, log_det(&(&info + jtj))))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((i, _)) = best else { break };
        if let Some((_, jtj)) = pool.get(i) {
            info += jtj;
        }
        chosen.push(i);
    }
    let fitted = chosen.len().saturating_sub(held_out).max(1);
    let picked: Vec<ViewPose> = chosen
        .iter()
        .enumerate()
        .filter_map(|(k, &i)| {
            pool.get(i).map(|(q, _)| ViewPose {
                joints_deg: *q,
                held_out: k >= fitted,
            })
        })
        .collect();
    short_path(centre, picked)
}

/// Greedy nearest-next order from `start` (by the sum of the joint changes, which the
/// firmware's time grows with).
fn short_path(start: &ArmJointsDeg, mut left: Vec<ViewPose>) -> Vec<ViewPose> {
    let mut at = *start;
    let mut out = Vec::with_capacity(left.len());
    let cost = |a: &ArmJointsDeg, b: &ArmJointsDeg| -> f64 {
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum()
    };
    while !left.is_empty() {
        let Some((i, _)) = left
            .iter()
            .enumerate()
            .min_by(|a, b| cost(&at, &a.1.joints_deg).total_cmp(&cost(&at, &b.1.joints_deg)))
        else {
            break;
        };
        let v = left.swap_remove(i);
        at = v.joints_deg;
        out.push(v);
    }
    out
}

/// The next view to take after `taken` (servo angles of the views so far): the candidate
/// that adds the most information about `params`, with the board in view as the model `p`
/// (the fit so far) predicts it; `None` when no candidate is left.
#[allow(clippy::too_many_arguments)]
pub fn next_view(
    model: &ArmModelFixed,
    p: &ArmParams,
    params: &[Param],
    centre: &ArmJointsDeg,
    taken: &[ArmJointsDeg],
    outline: &[Point3<f64>],
    s: &ViewSettings,
    servo_of: &dyn Fn(&ArmJointsDeg) -> [f64; 5],
) -> Option<ArmJointsDeg> {
    let params: Vec<Param> = params
        .iter()
        .copied()
        .filter(|p| !matches!(p, Param::HalfPlay(_)))
        .collect();
    let n = params.len();
    let mut info = DMatrix::zeros(n, n);
    for q in taken {
        let j = block(model, p, &params, &servo_of(q));
        info += j.transpose() * j;
    }
    let target = board_centre(model);
    let aim = |q: &ArmJointsDeg| aim_at(model, p, q, &target, servo_of);
    candidates(centre, s, &aim)
        .into_iter()
        .filter(|q| within_limits(q, s) && !taken.contains(q))
        .filter(|q| sees_board(model, p, &servo_of(q), outline, s))
        .map(|q| {
            let j = block(model, p, &params, &servo_of(&q));
            (q, log_det(&(&info + j.transpose() * j)))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(q, _)| q)
}
