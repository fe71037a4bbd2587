//! The run's own estimate of how far the arm's joints are from the model (`[sort.servo]
//! learn_joints`): every look of the visual servo that measured the cube against the jaws it
//! saw says where the jaws truly were (the cube's place from the survey, minus the offset the
//! look measured) for the joint angles they were commanded to. A small least-squares fit of
//! the joint errors of base, shoulder, elbow and wrist pitch (Gauss-Newton, damped towards
//! zero by a prior) explains those places; refit as looks accumulate, it moves the drop into
//! the bins (which no look sees) and the next approach (so its first look starts near).
//!
//! Pure: the model's forward kinematics come in as a function, so the fit can be checked on
//! synthetic looks with known errors.

use crate::joint::ArmJointsDeg;
use nalgebra::{SMatrix, SVector, Vector3};

/// The joints the fit estimates: base, shoulder, elbow, wrist pitch.
pub const FITTED: usize = 4;
/// Gauss-Newton rounds; a few settle the small fit.
const ROUNDS: usize = 10;
/// Step of the numeric Jacobian, deg.
const STEP_DEG: f64 = 0.05;
/// Rounds of reweighting: a look beyond `huber_k` sigmas of the fit counts less.
const REWEIGHT_ROUNDS: usize = 3;
const HUBER_K: f64 = 2.0;

/// One look that measured the cube against the jaws it saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The joint angles the arm was commanded to (the approach point), deg.
    pub joints_deg: ArmJointsDeg,
    /// The point in the jaw frame the look measured from (where the plan put the cube), mm.
    pub in_jaws_mm: [f64; 3],
    /// Where that point truly was (robot frame), mm: the cube's place minus the offset seen.
    pub true_mm: [f64; 3],
}

/// How the fit weighs its looks (`[sort.servo]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// A look's error across the view, mm (one sigma).
    pub sigma_mm: f64,
    /// Its error in height is this many times larger (the height comes from the cube's size).
    pub height_sigma_ratio: f64,
    /// The joint errors expected before any look, deg (one sigma): the fit's damping.
    pub prior_deg: f64,
    /// The looks' errors are largely shared (one bracket, one bias of the size-based height),
    /// so more looks than this weigh as much as this many: the damping keeps holding the
    /// directions the looks hardly see (shoulder, elbow and pitch turning together), count.
    pub max_weight_looks: f64,
}

/// The fitted joint errors `delta_deg` (base, shoulder, elbow, wrist pitch): the true arm at
/// commanded `q` stands where the model puts `q + delta`. `None` without samples or when the
/// fit fails (a singular system).
pub fn fit(
    samples: &[Sample],
    settings: &FitSettings,
    model: impl Fn(&ArmJointsDeg, [f64; 3]) -> [f64; 3],
) -> Option<[f64; FITTED]> {
    if samples.is_empty() || settings.sigma_mm <= 0.0 || settings.prior_deg <= 0.0 {
        return None;
    }
    let moved = |q: &ArmJointsDeg, d: &[f64; FITTED]| {
        let mut out = *q;
        for (o, e) in out.iter_mut().zip(d) {
            *o += e;
        }
        out
    };
    let sigmas = [
        settings.sigma_mm,
        settings.sigma_mm,
        settings.sigma_mm * settings.height_sigma_ratio.max(1e-6),
    ];
    let share = (settings.max_weight_looks / samples.len() as f64).min(1.0);
    let mut weights = vec![share; samples.len()];
    let mut delta = [0.0; FITTED];
    for _ in 0..REWEIGHT_ROUNDS {
        for _ in 0..ROUNDS {
            let prior = settings.prior_deg.powi(2);
            let mut jtj = SMatrix::<f64, FITTED, FITTED>::identity() / prior;
            let mut jtr = -SVector::<f64, FITTED>::from(delta) / prior;
            for (s, w) in samples.iter().zip(&weights) {
                let at = |d: &[f64; FITTED]| {
                    Vector3::from(model(&moved(&s.joints_deg, d), s.in_jaws_mm))
                };
                let p0 = at(&delta);
                let columns: [Vector3<f64>; FITTED] = std::array::from_fn(|k| {
                    let mut d = delta;
                    if let Some(v) = d.get_mut(k) {
                        *v += STEP_DEG;
                    }
                    (at(&d) - p0) / STEP_DEG
                });
                let j = SMatrix::<f64, 3, FITTED>::from_columns(&columns);
                let r = Vector3::from(s.true_mm) - p0;
                for ((row, r), sigma) in j.row_iter().zip(r.iter()).zip(&sigmas) {
                    let weighed = row.transpose() * (w / sigma.powi(2));
                    jtj += weighed * row;
                    jtr += weighed * *r;
                }
            }
            let step = jtj.try_inverse()? * jtr;
            for (d, s) in delta.iter_mut().zip(step.iter()) {
                *d += s;
            }
            if step.norm() < 1e-6 {
                break;
            }
        }
        // Huber weights from each look's normalised miss.
        for (s, w) in samples.iter().zip(weights.iter_mut()) {
            let p = model(&moved(&s.joints_deg, &delta), s.in_jaws_mm);
            let miss = s
                .true_mm
                .iter()
                .zip(p)
                .zip(&sigmas)
                .map(|((t, p), sigma)| ((t - p) / sigma).powi(2))
                .sum::<f64>()
                .sqrt();
            *w = share * if miss <= HUBER_K { 1.0 } else { HUBER_K / miss };
        }
    }
    delta.iter().all(|d| d.is_finite()).then_some(delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A toy planar-ish arm: the point depends on all four joints nonlinearly.
    fn model(q: &ArmJointsDeg, ahead: [f64; 3]) -> [f64; 3] {
        let [b, s, e, p] = [q[0], q[1], q[2], q[3]].map(f64::to_radians);
        let r = 120.0 * s.cos() + 110.0 * (s + e).cos() + (60.0 + ahead[2]) * (s + e + p).cos();
        let z = 120.0 * s.sin() + 110.0 * (s + e).sin() + (60.0 + ahead[2]) * (s + e + p).sin();
        [
            r * b.cos() - ahead[1] * b.sin(),
            r * b.sin() + ahead[1] * b.cos(),
            z,
        ]
    }

    fn settings() -> FitSettings {
        FitSettings {
            sigma_mm: 2.0,
            height_sigma_ratio: 3.0,
            prior_deg: 10.0,
            max_weight_looks: 100.0,
        }
    }

    fn looks(truth: [f64; 4], poses: &[ArmJointsDeg]) -> Vec<Sample> {
        poses
            .iter()
            .map(|q| {
                let mut t = *q;
                for (a, d) in t.iter_mut().zip(truth) {
                    *a += d;
                }
                Sample {
                    joints_deg: *q,
                    in_jaws_mm: [0.0, 0.0, 60.0],
                    true_mm: model(&t, [0.0, 0.0, 60.0]),
                }
            })
            .collect()
    }

    const POSES: [ArmJointsDeg; 6] = [
        [0.0, 20.0, -40.0, -60.0, 0.0],
        [15.0, 10.0, -30.0, -70.0, 0.0],
        [-20.0, 30.0, -60.0, -50.0, 0.0],
        [5.0, 0.0, -20.0, -80.0, 0.0],
        [-10.0, 25.0, -35.0, -75.0, 0.0],
        [25.0, 15.0, -55.0, -45.0, 0.0],
    ];

    /// How far the fit's prediction misses the truth at a pose none of the looks was taken
    /// at (a bin's, far out to the side and low), mm.
    fn miss_elsewhere(got: [f64; 4], truth: [f64; 4]) -> f64 {
        let far: ArmJointsDeg = [70.0, -10.0, -20.0, -60.0, 0.0];
        let at = |d: [f64; 4]| {
            let mut q = far;
            for (a, e) in q.iter_mut().zip(d) {
                *a += e;
            }
            model(&q, [0.0, 0.0, 60.0])
        };
        let (a, b) = (at(got), at(truth));
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn looks_at_several_poses_predict_the_jaws_at_a_pose_none_was_taken_at() {
        let truth = [-4.0, 3.0, -3.0, 4.0];
        let got = fit(&looks(truth, &POSES), &settings(), model).unwrap();
        assert!((got[0] - truth[0]).abs() < 0.1, "base {got:?}");
        let miss = miss_elsewhere(got, truth);
        assert!(miss < 1.5, "{miss} mm: {got:?} vs {truth:?}");
        // Without the fit the model would miss there by far more.
        assert!(miss_elsewhere([0.0; 4], truth) > 10.0);
    }

    #[test]
    fn a_wild_look_is_outweighed() {
        let truth = [2.0, 1.0, -1.0, 2.0];
        let mut samples = looks(truth, &POSES);
        samples[2].true_mm[0] += 60.0;
        let got = fit(&samples, &settings(), model).unwrap();
        let miss = miss_elsewhere(got, truth);
        assert!(miss < 3.0, "{miss} mm: {got:?} vs {truth:?}");
    }

    #[test]
    fn more_looks_than_the_cap_weigh_no_more_so_the_damping_still_holds() {
        // Forty looks at one pose see only its position: with the cap the unseen directions
        // stay near zero, without it they are free to wander as far as the noise pushes.
        let truth = [2.0, -2.0, 2.0, -2.0];
        let mut samples = Vec::new();
        for k in 0..40 {
            let mut s = looks(truth, &POSES[..1]).remove(0);
            s.true_mm[2] += if k % 2 == 0 { 3.0 } else { -1.0 };
            samples.push(s);
        }
        let capped = FitSettings {
            max_weight_looks: 6.0,
            ..settings()
        };
        let got = fit(&samples, &capped, model).unwrap();
        assert!(got.iter().all(|d| d.abs() < 6.0), "{got:?}");
    }

    #[test]
    fn nothing_to_fit_is_no_fit() {
        assert_eq!(fit(&[], &settings(), model), None);
    }
}
