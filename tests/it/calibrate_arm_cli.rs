//! `visarm calibrate-arm` end to end on a biased simulator: the offsets it recovers, `--write`
//! into a copy of the config (comments kept, a `.bak`), and the refusal of a poor fit.

use crate::support::*;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// One frame per view keeps the test short (a debug build registers slowly).
const ONE_FRAME: (&str, &str) = ("frames_per_view = 3 ", "frames_per_view = 1 ");

/// A copy of the shipped config in `dir` with `replace` applied to its text.
fn config_copy(dir: &Path, replace: &[(&str, &str)]) -> std::path::PathBuf {
    let mut text = std::fs::read_to_string(CONFIG).unwrap();
    for (from, to) in replace {
        assert!(text.contains(from), "{from} not in the config");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join("visarm.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn calibrate(config: &Path, extra: &[&str]) -> (Option<i32>, Value, String) {
    calibrate_views(config, "6", extra)
}

fn calibrate_views(config: &Path, views: &str, extra: &[&str]) -> (Option<i32>, Value, String) {
    let out = Command::new(BIN)
        .arg("--config")
        .arg(config)
        .args(["calibrate-arm", "--json", "--views", views])
        .args(extra)
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON ({e}): {}\n{}", stdout(&out), stderr(&out)));
    (out.status.code(), v, stderr(&out))
}

#[test]
fn a_biased_simulator_is_measured_and_written() {
    let dir = tempfile::tempdir().unwrap();
    // Steady joints: the noise's effect is the solver tests' business; here the whole
    // pipeline (moves, registration, fit, write) must recover the truth closely.
    let config = config_copy(
        dir.path(),
        &[
            ONE_FRAME,
            ("joint_noise_deg = 0.1 ", "joint_noise_deg = 0.0 "),
        ],
    );
    let original = std::fs::read_to_string(&config).unwrap();
    let (code, r, err) = calibrate(&config, &["--sim-bias", CALIBRATION_BIAS_ARG, "--write"]);
    assert_eq!(code, Some(0), "{r}\n{err}");
    for (joint, truth) in CALIBRATION_BIAS {
        let got = r["offsets_deg"][joint].as_f64().unwrap();
        assert!((got - truth).abs() < 0.1, "{joint}: {got} vs {truth}: {r}");
        let sigma = r["sigma_deg"][joint].as_f64().unwrap();
        assert!(sigma > 0.0 && sigma < 0.1, "{joint}: sigma {sigma}");
    }
    assert!(r["residual_px"]["before"].as_f64().unwrap() > 10.0, "{r}");
    assert!(r["residual_px"]["after"].as_f64().unwrap() < 0.3, "{r}");
    assert!(
        r["held_out"]["residual_px"]["after"].as_f64().unwrap() < 0.3,
        "{r}"
    );
    assert!(r["condition_number"].as_f64().unwrap() > 1.0, "{r}");
    assert_eq!(r["views"], 6, "{r}");
    assert!(r["arm_time_s"].as_f64().unwrap() > 0.0, "{r}");
    assert_eq!(r["written"], true, "{r}");
    let names: Vec<&str> = r["unobservable"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|u| u["name"].as_str())
        .collect();
    assert_eq!(names, ["wrist_roll"], "{r}");
    // Written in place, comments kept, the old text kept beside it.
    let text = std::fs::read_to_string(&config).unwrap();
    let written = visarm::config::Config::load(&config).unwrap();
    for (joint, truth) in CALIBRATION_BIAS {
        let j = visarm::joint::Joint::from_key(joint).unwrap();
        let v = written.joints.get(j).offset_deg;
        assert!((v - truth).abs() < 0.1, "{joint}: {v}");
    }
    assert!(
        text.contains("offset_deg = 4.") || text.contains("offset_deg = 3."),
        "{text}"
    );
    assert!(text.contains("# servo minus joint angle, deg"));
    let backup = std::fs::read_to_string(dir.path().join("visarm.toml.bak")).unwrap();
    assert_eq!(backup, original);
}

#[test]
fn write_refuses_a_poor_fit_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    // A bent camera bracket the fit does not model: the residual stays large.
    let config = config_copy(
        dir.path(),
        &[
            ONE_FRAME,
            (
                "rotation_rpy_deg = [0.0, 0.0, 0.0] }",
                "rotation_rpy_deg = [4.0, 0.0, 4.0] }",
            ),
        ],
    );
    let before = std::fs::read_to_string(&config).unwrap();
    let (code, r, err) = calibrate(&config, &["--sim-bias", "base=3", "--write"]);
    assert_eq!(code, Some(4), "{r}\n{err}");
    assert_eq!(r["written"], false, "{r}");
    let refusals = r["refusals"].as_array().unwrap();
    // The noise model (on in the shipped config) names it by its chi-square.
    assert!(
        refusals
            .iter()
            .any(|x| x.as_str().unwrap().contains("chi-square")),
        "{r}"
    );
    assert!(err.contains("not written"), "{err}");
    assert_eq!(std::fs::read_to_string(&config).unwrap(), before);
    assert!(!dir.path().join("visarm.toml.bak").exists());
}

/// A headless sort of seed 1 with `cubes` cubes on `config`: (sorted, first try).
fn sort(config: &Path, cubes: &str) -> (u64, u64) {
    let out = Command::new(BIN)
        .arg("--config")
        .arg(config)
        .args(["sort", "--sim", "--headless", "--seed", "1", "--json"])
        .args(["--cubes", cubes])
        .output()
        .unwrap();
    let r: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON ({e}): {}\n{}", stdout(&out), stderr(&out)));
    (
        r["cubes_sorted_correctly"].as_u64().unwrap(),
        r["first_try_successes"].as_u64().unwrap(),
    )
}

/// The simulated rig's true servo gains and biases.
const GAINS: [(&str, f64); 4] = [
    ("base", 0.96),
    ("shoulder", 1.04),
    ("elbow", 0.96),
    ("wrist_pitch", 1.04),
];

#[test]
fn servo_gains_are_fitted_written_and_then_the_rig_sorts() {
    let dir = tempfile::tempdir().unwrap();
    let config = config_copy(
        dir.path(),
        &[
            ONE_FRAME,
            ("joint_noise_deg = 0.1 ", "joint_noise_deg = 0.0 "),
            // Least squares: with joints that hold still its sigmas come from the tiny
            // residual (the noise model's, from six one-frame views, refuse the elbow and
            // wrist pitch offsets at sigma 0.8 deg).
            (
                "enabled = true                # weigh",
                "enabled = false               # weigh",
            ),
            (
                "bias_deg = { base = 0.0, shoulder = 0.0, elbow = 0.0, wrist_pitch = 0.0,",
                "bias_deg = { base = -4.0, shoulder = 3.0, elbow = 5.0, wrist_pitch = -3.0,",
            ),
            (
                "gain = { base = 1.0, shoulder = 1.0, elbow = 1.0, wrist_pitch = 1.0,",
                "gain = { base = 0.96, shoulder = 1.04, elbow = 0.96, wrist_pitch = 1.04,",
            ),
            // Gains need views spread over the joints' range, not only near the survey pose.
            ("estimate_gains = false ", "estimate_gains = true "),
            (
                "span_deg = [14.0, 10.0, 10.0, 14.0]",
                "span_deg = [14.0, 30.0, 15.0, 14.0]",
            ),
            ("candidates = 200 ", "candidates = 2000 "),
        ],
    );
    // The planner's model without the gains and offsets misses every cube (two: a miss
    // costs every retry).
    assert_eq!(sort(&config, "2").0, 0);
    let (code, r, err) = calibrate(&config, &["--write"]);
    assert_eq!(code, Some(0), "{r}\n{err}");
    assert_eq!(r["written"], true, "{r}");
    let written = visarm::config::Config::load(&config).unwrap();
    for (joint, truth) in GAINS {
        let j = visarm::joint::Joint::from_key(joint).unwrap();
        let fitted = r["estimates"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["name"] == format!("gain.{joint}"))
            .and_then(|e| e["value"].as_f64())
            .unwrap_or_else(|| panic!("no gain.{joint}: {r}"));
        assert!(
            (fitted - truth).abs() < 0.005,
            "{joint}: {fitted} vs {truth}: {r}"
        );
        let v = written.joints.get(j).gain;
        assert!(
            (v - fitted).abs() < 1e-4,
            "{joint}: written {v}, fitted {fitted}"
        );
    }
    let text = std::fs::read_to_string(&config).unwrap();
    assert!(text.contains("gain = 0.96"), "{text}");
    let (sorted, first) = sort(&config, "6");
    assert!(
        sorted >= 5 && first >= 5,
        "{sorted} sorted, {first} on the first try"
    );
}

#[test]
fn a_bent_bracket_does_not_cut_the_views_short() {
    let dir = tempfile::tempdir().unwrap();
    // A bracket shifted 4 mm and turned 2.5-3 degrees: the views that show the whole paper
    // are few, and a two-view fit of a dozen parameters, unheld, aimed the next view off
    // the board (the calibration stopped after 2-4 views).
    let config = config_copy(
        dir.path(),
        &[
            ONE_FRAME,
            ("estimate_mount = false", "estimate_mount = true"),
            // Least squares, which leaves the roll out and names it (the noise model's
            // tolerance prior holds it instead, and the wrist pitch offset is then unsure).
            (
                "enabled = true                # weigh",
                "enabled = false               # weigh",
            ),
            (
                "mount_error = { translation_mm = [0.0, 0.0, 0.0], rotation_rpy_deg = [0.0, 0.0, 0.0] }",
                "mount_error = { translation_mm = [4.0, -3.0, 4.0], rotation_rpy_deg = [0.0, -3.0, 2.5] }",
            ),
        ],
    );
    let (code, r, err) = calibrate_views(&config, "12", &["--sim-bias", "base=3,elbow=-2"]);
    assert_eq!(code, Some(0), "{r}\n{err}");
    assert_eq!(r["views"], 12, "{r}");
    assert_eq!(r["held_out"]["views"], 2, "{r}");
    // The bracket's roll turns the camera as the wrist pitch does: the offset is fitted and
    // the roll left as drawn (it is 0 here), and said so.
    let unobservable: Vec<&str> = r["unobservable"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|u| u["name"].as_str())
        .collect();
    assert!(unobservable.contains(&"mount.roll_deg"), "{r}");
    assert!(
        r["residual_px"]["after"].as_f64().unwrap()
            < r["residual_px"]["before"].as_f64().unwrap() / 4.0,
        "{r}"
    );
    // Never sure and wrong: each offset is within three of its sigmas of the truth.
    for (joint, truth) in [
        ("base", 3.0),
        ("shoulder", 0.0),
        ("elbow", -2.0),
        ("wrist_pitch", 0.0),
    ] {
        let got = r["offsets_deg"][joint].as_f64().unwrap();
        let sigma = r["sigma_deg"][joint].as_f64().unwrap();
        assert!(
            (got - truth).abs() < 3.0 * sigma,
            "{joint}: {got} ± {sigma} vs {truth}: {r}"
        );
    }
}

#[test]
fn with_the_jaws_a_bent_bracket_s_roll_is_told_from_the_wrist_pitch() {
    let dir = tempfile::tempdir().unwrap();
    // The bracket turned about the wrist pitch's axis too: the board alone cannot tell that
    // roll from the wrist pitch offset; the fingers in view can.
    let config = config_copy(
        dir.path(),
        &[
            ONE_FRAME,
            ("estimate_mount = false", "estimate_mount = true"),
            (
                "[calibration.jaws]\nenabled = false",
                "[calibration.jaws]\nenabled = true",
            ),
            (
                "mount_error = { translation_mm = [0.0, 0.0, 0.0], rotation_rpy_deg = [0.0, 0.0, 0.0] }",
                "mount_error = { translation_mm = [4.0, -3.0, 5.0], rotation_rpy_deg = [2.5, -3.0, 2.0] }",
            ),
        ],
    );
    let (code, r, err) = calibrate_views(
        &config,
        "12",
        &["--sim-bias", "base=3,shoulder=-2,elbow=2,wrist_pitch=-4"],
    );
    assert_eq!(code, Some(0), "{r}\n{err}");
    assert!(r["jaws"]["frames"].as_u64().unwrap() >= 8, "{r}");
    assert!(
        r["jaws"]["residual_px"]["after"].as_f64().unwrap() < 1.0,
        "{r}"
    );
    assert_eq!(r["unobservable"].as_array().map(Vec::len), Some(0), "{r}");
    let roll = r["estimates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "mount.roll_deg")
        .unwrap();
    let (value, sigma) = (
        roll["value"].as_f64().unwrap(),
        roll["sigma"].as_f64().unwrap(),
    );
    assert!(
        (value - 2.5).abs() < (3.0 * sigma).max(0.3),
        "roll {value} ± {sigma}: {r}"
    );
    // Never sure and wrong: each offset within three of its sigmas of the truth, the wrist
    // pitch's among them.
    for (joint, truth) in [
        ("base", 3.0),
        ("shoulder", -2.0),
        ("elbow", 2.0),
        ("wrist_pitch", -4.0),
    ] {
        let got = r["offsets_deg"][joint].as_f64().unwrap();
        let sigma = r["sigma_deg"][joint].as_f64().unwrap();
        assert!(
            (got - truth).abs() < (3.0 * sigma).max(0.15),
            "{joint}: {got} ± {sigma} vs {truth}: {r}"
        );
    }
    assert!(r["tool_sigma_mm"]["max"].as_f64().unwrap() > 0.0, "{r}");
}

#[test]
fn a_wrist_pitch_bias_moves_the_survey_pose_within_reach_and_the_rig_sorts() {
    // The shipped survey pose holds the wrist pitch at 90 deg, the firmware's end: with a
    // +2.5 deg offset its servo would need 92.5 deg. The write moves it to the nearest pose
    // the gate accepts and the calibrated model sees the whole board from.
    let dir = tempfile::tempdir().unwrap();
    let config = config_copy(
        dir.path(),
        &[
            ONE_FRAME,
            ("joint_noise_deg = 0.1 ", "joint_noise_deg = 0.0 "),
        ],
    );
    let bias = "base=3,wrist_pitch=2.5";
    let (code, r, err) = calibrate(&config, &["--sim-bias", bias, "--write"]);
    assert_eq!(code, Some(0), "{r}\n{err}");
    assert_eq!(r["written"], true, "{r}");
    let moved = &r["survey_moved"];
    assert_eq!(
        moved["from_deg"],
        serde_json::json!([-6.0, 29.0, 77.0, 90.0, -10.0])
    );
    assert_eq!(
        moved["to_deg"],
        serde_json::json!([-6.0, 29.0, 77.0, 87.0, -10.0]),
        "{r}"
    );
    assert!(
        moved["why"].as_str().unwrap().contains("wrist_pitch"),
        "{r}"
    );
    let written = visarm::config::Config::load(&config).unwrap();
    assert_eq!(written.poses.survey_deg, [-6.0, 29.0, 77.0, 87.0, -10.0]);
    let text = std::fs::read_to_string(&config).unwrap();
    assert!(
        text.contains("# camera sees the whole board"),
        "comment kept: {text}"
    );
    // The sort reaches its survey pose and sees the board from there.
    let out = Command::new(BIN)
        .arg("--config")
        .arg(&config)
        .args([
            "sort",
            "--sim",
            "--headless",
            "--seed",
            "1",
            "--json",
            "--cubes",
            "3",
        ])
        .args(["--sim-bias", bias])
        .output()
        .unwrap();
    let s: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON ({e}): {}\n{}", stdout(&out), stderr(&out)));
    assert_eq!(s["cubes_sorted_correctly"], 3, "{s}");
}
