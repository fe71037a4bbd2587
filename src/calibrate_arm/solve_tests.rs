//! The solver on synthetic views with known parameters.

use super::*;
use crate::config::Config;
use crate::joint::Joint;
use crate::vision::jaw_view::signed_distance;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn truth(config: &Config) -> ArmParams {
    let mut p = nominal_params(config);
    p.offset_deg = [3.0, -2.5, 4.0, -5.0, 0.0];
    p.gain = [1.02, 0.97, 1.03, 0.98, 1.0];
    p.compliance_deg_per_kg_m = 60.0;
    p.half_play_deg = [0.4, 0.3, 0.4, 0.5, 0.0];
    p.a_mm[1] += 2.0;
    p.a_mm[2] -= 1.5;
    p
}

/// The views `choose` picks on the nominal arm around the survey pose (whole-degree servo
/// angles, as the firmware takes them); the noise-model tests choose theirs here too.
pub(super) fn chosen(
    config: &Config,
    params: &[Param],
    settings: &ViewSettings,
    held_out: usize,
) -> Vec<ViewPose> {
    let outline = crate::workspace::BoardGeometry::from_config(&config.board).outline(12.0);
    let map = crate::servo::ServoMap::from_config(config);
    choose(
        &nominal(config),
        &nominal_params(config),
        params,
        &config.poses.survey_deg,
        &outline,
        settings,
        &|q| map.whole_servo_deg(q),
        held_out,
    )
}

fn poses(config: &Config, params: &[Param]) -> Vec<ViewPose> {
    chosen(config, params, &view_settings(config), 2)
}

/// Views as the true arm would give them; `noise` turns and shifts each measured pose by a
/// fixed pseudo-random amount of that size (deg, mm).
fn views(config: &Config, truth: &ArmParams, poses: &[ViewPose], noise: f64) -> Vec<View> {
    let model = nominal(config);
    poses
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let servo = v.joints_deg;
            let approach = if i % 2 == 0 { [1.0; 5] } else { [-1.0; 5] };
            let exact = model.board_in_camera(truth, &servo, &approach);
            let k = i as f64 + 1.0;
            let wobble = Isometry3::from_parts(
                Translation3::new(
                    noise * (k * 1.7).sin(),
                    noise * (k * 2.3).cos(),
                    noise * (k * 0.9).sin(),
                ),
                UnitQuaternion::from_scaled_axis(
                    Vector3::new((k * 3.1).sin(), (k * 1.3).cos(), (k * 2.9).sin())
                        * (noise * 0.5).to_radians(),
                ),
            );
            View {
                servo_deg: servo,
                approach,
                board_in_camera: wobble * exact,
                jaws: Vec::new(),
            }
        })
        .collect()
}

fn settings() -> FitSettings {
    FitSettings {
        max_iterations: 50,
        min_singular_ratio: 1e-4,
        prior: None,
        noise: None,
        tolerance: None,
    }
}

/// The fit of `params` to `views` from the config's values, without a prior.
fn fit_views(config: &Config, params: &[Param], views: &[View]) -> Fit {
    fit(
        &nominal(config),
        &nominal_params(config),
        params,
        views,
        &settings(),
    )
}

fn estimate(fit: &Fit, p: Param) -> &Estimate {
    fit.estimates.iter().find(|e| e.param == p).unwrap()
}

#[test]
fn recovers_every_parameter_exactly_without_noise() {
    let mut config = crate::config::shipped();
    config.calibration.estimate_compliance = true;
    let params = params_to_estimate(&config);
    let mut truth = truth(&config);
    truth.gain = [1.0; 5];
    truth.a_mm = nominal_params(&config).a_mm;
    let poses = poses(&config, &params);
    assert_eq!(poses.len(), 12);
    let views = views(&config, &truth, &poses, 0.0);
    let fit = fit_views(&config, &params, &views);
    assert!(fit.rms_before_px > 20.0, "{}", fit.rms_before_px);
    assert!(fit.rms_after_px < 1e-4, "{}", fit.rms_after_px);
    for &p in &params {
        if p == Param::Offset(Joint::WristRoll) {
            continue;
        }
        let e = estimate(&fit, p);
        assert!(
            (e.value - truth.get(p)).abs() < 1e-3,
            "{p:?}: {} vs {}",
            e.value,
            truth.get(p)
        );
    }
    assert!(fit.condition_number.is_finite() && fit.condition_number > 1.0);
}

#[test]
fn noise_degrades_gracefully_and_sigma_covers_the_error() {
    let config = crate::config::shipped();
    let params = params_to_estimate(&config);
    let mut truth = truth(&config);
    truth.gain = [1.0; 5];
    truth.a_mm = nominal_params(&config).a_mm;
    let poses = poses(&config, &params);
    let views = views(&config, &truth, &poses, 0.1);
    let fit = fit_views(&config, &params, &views);
    for j in [
        Joint::Base,
        Joint::Shoulder,
        Joint::Elbow,
        Joint::WristPitch,
    ] {
        let e = estimate(&fit, Param::Offset(j));
        let err = (e.value - truth.get(Param::Offset(j))).abs();
        assert!(err < 0.6, "{j}: off by {err}");
        assert!(err < 3.0 * e.sigma, "{j}: off by {err}, sigma {}", e.sigma);
        assert!(e.sigma > 0.0 && e.sigma < 1.0, "{j}: sigma {}", e.sigma);
    }
    assert!(fit.rms_after_px < fit.rms_before_px / 5.0);
}

#[test]
fn unobservable_parameters_are_named_not_fitted() {
    let mut config = crate::config::shipped();
    config.calibration.estimate_mount = true;
    config.calibration.estimate_gains = true;
    let params = params_to_estimate(&config);
    let truth = truth(&config);
    let poses = poses(&config, &params);
    let views = views(&config, &truth, &poses, 0.0);
    let fit = fit_views(&config, &params, &views);
    let left_out: Vec<Param> = fit.unobservable.iter().map(|u| u.param).collect();
    // The camera rides on frame 4: the wrist roll moves nothing it sees.
    assert!(
        left_out.contains(&Param::Offset(Joint::WristRoll)),
        "{left_out:?}"
    );
    // The wrist pitch offset and the bracket turn the camera alike: one of them goes.
    assert_eq!(left_out.len(), 2, "{:?}", fit.unobservable);
    assert!(fit.estimates.iter().all(|e| e.sigma.is_finite()));
}

#[test]
fn a_bracket_angle_that_turns_the_camera_as_the_wrist_pitch_is_left_as_drawn() {
    let mut config = crate::config::shipped();
    config.calibration.estimate_mount = true;
    let params = params_to_estimate(&config);
    let mut truth = truth(&config);
    truth.gain = [1.0; 5];
    truth.a_mm = nominal_params(&config).a_mm;
    truth.compliance_deg_per_kg_m = nominal_params(&config).compliance_deg_per_kg_m;
    // A bracket shifted and turned, but not about the wrist pitch's axis.
    truth.mount_error = [2.0, -1.5, 3.0, 0.0, -2.0, 1.5];
    let poses = poses(&config, &params);
    let views = views(&config, &truth, &poses, 0.0);
    let fit = fit_views(&config, &params, &views);
    let left_out: Vec<Param> = fit.unobservable.iter().map(|u| u.param).collect();
    // The offset is what the arm is calibrated for: the bracket's angle goes, not it.
    assert!(
        left_out.contains(&Param::Mount(3)),
        "{:?}",
        fit.unobservable
    );
    assert!(
        !left_out.contains(&Param::Offset(Joint::WristPitch)),
        "{:?}",
        fit.unobservable
    );
    for j in [
        Joint::Base,
        Joint::Shoulder,
        Joint::Elbow,
        Joint::WristPitch,
    ] {
        let e = estimate(&fit, Param::Offset(j));
        let t = truth.get(Param::Offset(j));
        assert!(
            (e.value - t).abs() < 1e-2,
            "{j}: {} vs {t}; rms {} px, left out {:?}, {} iterations",
            e.value,
            fit.rms_after_px,
            fit.unobservable,
            fit.iterations
        );
    }
}

#[test]
fn the_steering_prior_keeps_a_two_view_fit_near_the_config() {
    let mut config = crate::config::shipped();
    config.calibration.estimate_mount = true;
    config.calibration.estimate_gains = true;
    let params = params_to_estimate(&config);
    let mut truth = truth(&config);
    truth.mount_error = [3.0, -2.0, 4.0, 1.5, -2.0, 2.0];
    let poses = poses(&config, &params);
    let all = views(&config, &truth, &poses, 0.05);
    let (two, rest) = all.split_at(2);
    let (model, start) = (nominal(&config), nominal_params(&config));
    let free = fit(&model, &start, &params, two, &settings());
    let steered = fit(
        &model,
        &start,
        &params,
        two,
        &FitSettings {
            prior: Some(config.calibration.steer_prior.clone()),
            noise: None,
            tolerance: None,
            ..settings()
        },
    );
    // What the running fit is for: predicting the views not yet taken.
    let unseen = |p: &ArmParams| rms(&residuals(&model, p, rest));
    assert!(
        unseen(&steered.params) < unseen(&free.params),
        "steered {} px, free {} px on the views not yet taken",
        unseen(&steered.params),
        unseen(&free.params)
    );
    assert!(
        unseen(&steered.params) < unseen(&start),
        "{}",
        unseen(&start)
    );
    // Every parameter is kept (the prior pins what two views do not see), none far out.
    assert!(
        steered.unobservable.is_empty(),
        "{:?}",
        steered.unobservable
    );
    let prior = &config.calibration.steer_prior;
    for &p in &params {
        let limit = 3.0 * super::prior::sigma(prior, p);
        let moved = (steered.params.get(p) - start.get(p)).abs();
        assert!(moved < limit, "{p:?} moved {moved}, beyond 3 prior sigmas");
    }
}

#[test]
fn an_aimed_pose_sees_the_board_centre_at_the_image_centre() {
    let config = crate::config::shipped();
    let model = nominal(&config);
    let p = nominal_params(&config);
    let servo_of = |q: &crate::joint::ArmJointsDeg| {
        let mut s = [0.0; 5];
        s.copy_from_slice(q);
        s.map(f64::round)
    };
    let n = model.board_points.len() as f64;
    let sum = model
        .board_points
        .iter()
        .fold(Vector3::zeros(), |acc, b| acc + b.coords);
    let target = model.board_to_robot * nalgebra::Point3::from(sum / n);
    let [_, _, cx, cy] = model.pinhole;
    let off_centre = |q: &crate::joint::ArmJointsDeg| {
        let c = model.camera_to_robot(&p, &servo_of(q), &[0.0; 5]).inverse() * target;
        let [u, v] = model.pixel(&c);
        ((u - cx).powi(2) + (v - cy).powi(2)).sqrt()
    };
    let mut q = config.poses.survey_deg;
    q[1] += 20.0;
    q[2] -= 15.0;
    let aimed = super::views::aim_at(&model, &p, &q, &target, &servo_of);
    assert!(off_centre(&q) > 150.0, "{}", off_centre(&q));
    // Whole servo degrees: within about one degree's worth of pixels.
    assert!(
        off_centre(&aimed) < 25.0,
        "{aimed:?}: {}",
        off_centre(&aimed)
    );
    assert_eq!((aimed[1], aimed[2], aimed[4]), (q[1], q[2], q[4]));
}

#[test]
fn aimed_candidates_make_the_gains_better_observable_over_a_wide_span() {
    let mut config = crate::config::shipped();
    config.calibration.span_deg = [4.0, 30.0, 30.0, 4.0];
    config.calibration.estimate_gains = true;
    config.calibration.estimate_play = false;
    let params: Vec<Param> = params_to_estimate(&config)
        .into_iter()
        .filter(|p| *p != Param::Offset(Joint::WristRoll))
        .collect();
    let model = nominal(&config);
    let start = nominal_params(&config);
    let condition = |config: &Config| {
        let poses = poses(config, &params);
        assert_eq!(poses.len(), 12);
        let v = views(config, &start, &poses, 0.0);
        observability(&model, &start, &params, &v)
    };
    let box_spread = condition(&config);
    config.calibration.aim = true;
    let aimed = condition(&config);
    assert!(aimed < 0.8 * box_spread, "aimed {aimed} vs {box_spread}");
}

/// `views` with the jaw fingers' outlines as the true arm shows them: points every `step_px`
/// along each predicted edge, each moved `noise_px` in or out (fixed pseudo-random).
fn with_jaws(
    model: &ArmModelFixed,
    truth: &ArmParams,
    views: &mut [View],
    step_px: f64,
    noise_px: f64,
) {
    for (i, v) in views.iter_mut().enumerate() {
        let outlines = model
            .finger_outlines(truth, &v.servo_deg, &v.approach)
            .unwrap();
        let mut k = i as f64;
        for (finger, o) in outlines.iter().enumerate() {
            for (a, b) in o.iter().zip(o.iter().cycle().skip(1)) {
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len = (dx * dx + dy * dy).sqrt();
                let n = (len / step_px).floor() as usize;
                for s in 1..n {
                    k += 1.0;
                    let t = s as f64 / n as f64;
                    let e = noise_px * (k * 2.7).sin();
                    // The outward normal of a counter-clockwise outline in image axes.
                    let (nx, ny) = (dy / len, -dx / len);
                    let (nx, ny) =
                        if signed_distance(o, [a[0] + t * dx + nx, a[1] + t * dy + ny]) > 0.0 {
                            (nx, ny)
                        } else {
                            (-nx, -ny)
                        };
                    v.jaws.push(JawPoint {
                        finger,
                        px: [a[0] + t * dx + e * nx, a[1] + t * dy + e * ny],
                    });
                }
            }
        }
    }
}

/// The shipped config fitting the bracket with the jaws in view.
fn jaws_config() -> Config {
    let mut config = crate::config::shipped();
    config.calibration.estimate_mount = true;
    config.calibration.jaws.enabled = true;
    config
}

/// Board views of the chosen poses for `params`, `noise` px, with the fingers' outlines
/// every 3 px, each `jaw_noise_px` off.
fn jaw_views(
    config: &Config,
    params: &[Param],
    truth: &ArmParams,
    noise: f64,
    jaw_noise_px: f64,
) -> Vec<View> {
    let poses = poses(config, params);
    let mut views = views(config, truth, &poses, noise);
    with_jaws(&nominal(config), truth, &mut views, 3.0, jaw_noise_px);
    views
}

fn bent_bracket(config: &Config) -> ArmParams {
    let mut truth = truth(config);
    truth.gain = [1.0; 5];
    truth.a_mm = nominal_params(config).a_mm;
    truth.compliance_deg_per_kg_m = nominal_params(config).compliance_deg_per_kg_m;
    // Turned about the wrist pitch's axis too, and the wrist roll off.
    truth.mount_error = [2.0, -1.5, 3.0, 2.5, -2.0, 1.5];
    truth.offset_deg[4] = 2.0;
    truth
}

#[test]
fn the_jaws_tell_the_bracket_roll_from_the_wrist_pitch_exactly_without_noise() {
    let config = jaws_config();
    let params = params_to_estimate(&config);
    let truth = bent_bracket(&config);
    let views = jaw_views(&config, &params, &truth, 0.0, 0.0);
    let fit = fit_views(&config, &params, &views);
    assert!(fit.unobservable.is_empty(), "{:?}", fit.unobservable);
    let [before, after] = fit.jaw_rms_px.unwrap();
    assert!(before > 10.0 && after < 1e-3, "{before} -> {after}");
    for p in params {
        let e = estimate(&fit, p);
        assert!(
            (e.value - truth.get(p)).abs() < 1e-2,
            "{}: {} vs {}",
            p.name(),
            e.value,
            truth.get(p)
        );
    }
}

#[test]
fn with_noisy_jaws_the_offsets_stay_within_their_sigmas() {
    let config = jaws_config();
    let params = params_to_estimate(&config);
    let truth = bent_bracket(&config);
    let views = jaw_views(&config, &params, &truth, 0.3, 0.5);
    let fit = fit_views(&config, &params, &views);
    assert!(fit.unobservable.is_empty(), "{:?}", fit.unobservable);
    for j in [
        Joint::Base,
        Joint::Shoulder,
        Joint::Elbow,
        Joint::WristPitch,
        Joint::WristRoll,
    ] {
        let e = estimate(&fit, Param::Offset(j));
        let t = truth.get(Param::Offset(j));
        assert!(e.sigma < 1.0 && e.sigma > 0.0, "{j}: sigma {}", e.sigma);
        assert!(
            (e.value - t).abs() < 3.0 * e.sigma.max(0.05),
            "{j}: {} vs {t}, sigma {}",
            e.value,
            e.sigma
        );
    }
}

#[test]
fn without_the_jaws_the_bracket_roll_is_still_named_unobservable() {
    let mut config = crate::config::shipped();
    config.calibration.estimate_mount = true;
    let params = params_to_estimate(&config);
    let truth = bent_bracket(&config);
    let poses = poses(&config, &params);
    let views = views(&config, &truth, &poses, 0.0);
    let fit = fit_views(&config, &params, &views);
    assert!(fit.jaw_rms_px.is_none());
    let left_out: Vec<Param> = fit.unobservable.iter().map(|u| u.param).collect();
    assert!(left_out.contains(&Param::Mount(3)), "{left_out:?}");
    assert!(
        left_out.contains(&Param::Offset(Joint::WristRoll)),
        "{left_out:?}"
    );
}

#[test]
fn a_bracket_that_puts_only_the_finger_tips_in_view_is_still_recovered() {
    let config = jaws_config();
    let params = params_to_estimate(&config);
    let mut truth = bent_bracket(&config);
    truth.offset_deg = [6.0, -5.0, 4.0, -7.0, 2.0];
    truth.mount_error = [4.0, -3.0, 5.0, 2.5, -3.0, 2.0];
    let mut views = jaw_views(&config, &params, &truth, 0.0, 0.0);
    let height = f64::from(config.camera.height_px) - 5.0;
    for v in &mut views {
        v.jaws.retain(|j| j.px[1] < height && j.px[0] > 5.0);
    }
    assert!(
        views.iter().all(|v| v.jaws.len() > 20),
        "{}",
        views[0].jaws.len()
    );
    let fit = fit_views(&config, &params, &views);
    assert!(fit.unobservable.is_empty(), "{:?}", fit.unobservable);
    for p in params {
        let e = estimate(&fit, p);
        assert!(
            (e.value - truth.get(p)).abs() < 1e-2,
            "{}: {} vs {}; jaws {:?} px",
            p.name(),
            e.value,
            truth.get(p),
            fit.jaw_rms_px
        );
    }
}

#[test]
fn the_fit_s_uncertainty_carried_to_the_tool_grows_with_the_noise() {
    let config = crate::config::shipped();
    let params = params_to_estimate(&config);
    // Only what the fit estimates is off: the residuals are the noise.
    let mut truth = truth(&config);
    truth.gain = [1.0; 5];
    truth.a_mm = nominal_params(&config).a_mm;
    truth.compliance_deg_per_kg_m = nominal_params(&config).compliance_deg_per_kg_m;
    let poses = poses(&config, &params);
    let model = nominal(&config);
    let sigma = |noise: f64| {
        let views = views(&config, &truth, &poses, noise);
        let fit = fit_views(&config, &params, &views);
        tool_sigma(&model, &fit, &with_fit(&config, &fit)).unwrap()
    };
    let quiet = sigma(0.1);
    let loud = sigma(0.5);
    assert_eq!(quiet.poses, 5);
    assert!(
        quiet.max_mm > 0.0 && quiet.max_mm < loud.max_mm,
        "{quiet:?} {loud:?}"
    );
    // About in proportion (the residuals scale the variance).
    assert!(loud.max_mm / quiet.max_mm > 3.0, "{quiet:?} {loud:?}");
}
