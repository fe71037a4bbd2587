//! The noise-model fit (generalised least squares with the tolerance prior) on synthetic
//! frames whose true joints jitter anew in each frame, as the simulator's and a real arm's do.

use super::*;
use crate::config::{Config, NoiseModel};
use crate::joint::Joint;
use crate::sim::rng::SimRng;

const OFFSETS: [Joint; 4] = [
    Joint::Base,
    Joint::Shoulder,
    Joint::Elbow,
    Joint::WristPitch,
];

fn config() -> Config {
    let mut config = crate::config::shipped();
    let c = &mut config.calibration;
    c.noise.enabled = true;
    c.estimate_gains = true;
    c.estimate_dh = true;
    c.span_deg = [14.0, 30.0, 15.0, 14.0];
    c.candidates = 2000;
    config
}

/// A rig off its drawing everywhere the fit looks (the bracket as drawn).
fn truth(config: &Config) -> ArmParams {
    let mut p = nominal_params(config);
    p.offset_deg = [3.0, -2.5, 4.0, -5.0, 0.0];
    p.gain = [1.02, 0.97, 1.03, 0.98, 1.0];
    p.half_play_deg = [0.4, 0.3, 0.4, 0.5, 0.0];
    for (i, (a, d)) in [(0.5, 1.0), (2.0, -1.0), (-1.5, 0.5), (1.0, 0.0), (0.0, 0.0)]
        .into_iter()
        .enumerate()
    {
        p.a_mm[i] += a;
        p.d_mm[i] += d;
    }
    p.alpha_deg[1] += 0.3;
    p.alpha_deg[2] -= 0.2;
    p
}

fn poses(config: &Config, params: &[Param], count: usize) -> Vec<[f64; 5]> {
    let map = crate::servo::ServoMap::from_config(config);
    let mut settings = view_settings(config);
    settings.count = count;
    super::solve_tests::chosen(config, params, &settings, 0)
        .into_iter()
        .map(|v| map.whole_servo_deg(&v.joints_deg))
        .collect()
}

/// `frames` frames at each servo pose as the true arm gives them: each frame's true joints
/// jitter by `joint_sd_deg` (white, per joint), what the model cannot know.
fn frames(
    config: &Config,
    truth: &ArmParams,
    servo: &[[f64; 5]],
    frames: usize,
    joint_sd_deg: f64,
    rng: &mut SimRng,
) -> Vec<View> {
    let model = nominal(config);
    let mut out = Vec::new();
    for (i, s) in servo.iter().enumerate() {
        let approach = if i % 2 == 0 { [1.0; 5] } else { [-1.0; 5] };
        for _ in 0..frames {
            // A true joint turned by dq is the servo turned by dq / (direction * gain).
            let mut turned = *s;
            for (k, t) in turned.iter_mut().enumerate() {
                *t += joint_sd_deg * rng.normal() / (model.direction[k] * truth.gain[k]);
            }
            out.push(View {
                servo_deg: *s,
                approach,
                board_in_camera: model.board_in_camera(truth, &turned, &approach),
                jaws: Vec::new(),
            });
        }
    }
    out
}

fn settings(config: &Config, noise: Option<NoiseModel>) -> FitSettings {
    FitSettings {
        max_iterations: 50,
        min_singular_ratio: 1e-4,
        prior: None,
        tolerance: noise.as_ref().map(|_| config.calibration.tolerance.clone()),
        noise,
    }
}

fn offset(fit: &Fit, j: Joint) -> &Estimate {
    fit.estimates
        .iter()
        .find(|e| e.param == Param::Offset(j))
        .unwrap()
}

#[test]
fn the_noise_model_fit_recovers_every_parameter_exactly_without_noise() {
    // Without the tolerance prior: the parameters these views see, found exactly.
    let mut config = config();
    config.calibration.estimate_dh = false;
    config.calibration.estimate_links = true;
    let params = params_to_estimate(&config);
    let mut truth = truth(&config);
    let drawn = nominal_params(&config);
    (truth.d_mm, truth.alpha_deg) = (drawn.d_mm, drawn.alpha_deg);
    truth.a_mm = [
        drawn.a_mm[0],
        truth.a_mm[1],
        truth.a_mm[2],
        drawn.a_mm[3],
        drawn.a_mm[4],
    ];
    let servo = poses(&config, &params, 12);
    let views = frames(&config, &truth, &servo, 1, 0.0, &mut SimRng::stream(1, 1));
    let mut s = settings(&config, Some(config.calibration.noise.clone()));
    s.tolerance = None;
    let fit = fit(&nominal(&config), &drawn, &params, &views, &s);
    assert!(fit.rms_before_px > 20.0, "{}", fit.rms_before_px);
    assert!(fit.rms_after_px < 1e-3, "{}", fit.rms_after_px);
    for e in &fit.estimates {
        let err = e.value - truth.get(e.param);
        assert!(err.abs() < 1e-3, "{:?}: off by {err}", e.param);
    }
    assert!(fit.chi2_per_dof.unwrap() < 1e-3);
}

#[test]
fn with_every_link_held_by_its_tolerance_the_offsets_stand_on_the_views() {
    // Every DH row's a, d and alpha fitted too, held by the tolerance prior: without noise
    // the offsets are found within their sigmas (near the survey pose the elbow's and the
    // wrist pitch's trade with the gains and link lengths: about a degree); the DH offsets
    // d of the three parallel axes show only as their sum, and the prior holding the rest
    // says so.
    let config = config();
    let params = params_to_estimate(&config);
    let truth = truth(&config);
    let servo = poses(&config, &params, 12);
    let views = frames(&config, &truth, &servo, 1, 0.0, &mut SimRng::stream(1, 1));
    let s = settings(&config, Some(config.calibration.noise.clone()));
    let fit = fit(
        &nominal(&config),
        &nominal_params(&config),
        &params,
        &views,
        &s,
    );
    assert!(fit.rms_after_px < 0.1, "{}", fit.rms_after_px);
    for j in OFFSETS {
        let e = offset(&fit, j);
        let err = e.value - truth.get(Param::Offset(j));
        assert!(!e.from_prior, "{j} should stand on the views");
        assert!(
            err.abs() < 2.0 * e.sigma,
            "{j}: off by {err}, sigma {}",
            e.sigma
        );
    }
    assert!(
        fit.estimates
            .iter()
            .any(|e| matches!(e.param, Param::LinkD(1..=3)) && e.from_prior)
    );
}

/// Over `trials` rigs' worth of jittered frames, the RMS of each offset's error over its
/// sigma, for a fit with or without the noise model.
fn z_rms(config: &Config, noise: Option<NoiseModel>, trials: u64) -> f64 {
    let params = params_to_estimate(config);
    let truth = truth(config);
    let servo = poses(config, &params, 10);
    let s = settings(config, noise);
    let (model, start) = (nominal(config), nominal_params(config));
    let mut sum = 0.0;
    let mut n = 0.0;
    for t in 0..trials {
        let views = frames(config, &truth, &servo, 3, 0.1, &mut SimRng::stream(t, 7));
        let fit = fit(&model, &start, &params, &views, &s);
        for j in OFFSETS {
            let e = offset(&fit, j);
            let z = (e.value - truth.get(Param::Offset(j))) / e.sigma;
            sum += z * z;
            n += 1.0;
        }
    }
    (sum / n).sqrt()
}

#[test]
fn with_the_noise_model_the_sigmas_are_honest_for_jittering_joints() {
    let config = config();
    let z = z_rms(&config, Some(config.calibration.noise.clone()), 20);
    assert!((0.6..1.5).contains(&z), "errors over sigmas: RMS {z}");
}

#[test]
fn a_bracket_the_model_leaves_as_drawn_is_refused_by_its_chi_square() {
    let config = config();
    let params = params_to_estimate(&config);
    assert!(!params.iter().any(|p| matches!(p, Param::Mount(_))));
    let mut truth = truth(&config);
    truth.mount_error = [5.0, -5.0, 5.0, 0.0, 2.0, 0.0];
    let servo = poses(&config, &params, 12);
    let views = frames(&config, &truth, &servo, 3, 0.1, &mut SimRng::stream(3, 7));
    let s = settings(&config, Some(config.calibration.noise.clone()));
    let model = nominal(&config);
    let start = nominal_params(&config);
    let fit = fit(&model, &start, &params, &views, &s);
    let chi2 = fit.chi2_per_dof.unwrap();
    assert!(
        chi2 > config.calibration.noise.max_chi2_per_dof,
        "chi-square per dof {chi2}"
    );
    let limits = Limits {
        required: OFFSETS.to_vec(),
        max_offset_deg: 15.0,
        gain_range: [0.9, 1.1],
        max_sigma_deg: 0.6,
        max_residual_px: 2.0,
        noise: Some(config.calibration.noise.clone()),
    };
    let judged = judge(&model, &start, &fit, &views, &[], &limits);
    assert!(
        judged.refusals.iter().any(|r| r.contains("chi-square")),
        "{:?}",
        judged.refusals
    );
}
