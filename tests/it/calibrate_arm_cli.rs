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
    let out = Command::new(BIN)
        .arg("--config")
        .arg(config)
        .args(["calibrate-arm", "--json", "--views", "6"])
        .args(extra)
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON ({e}): {}\n{}", stdout(&out), stderr(&out)));
    (out.status.code(), v, stderr(&out))
}

const BIAS: [(&str, f64); 4] = [
    ("base", 4.0),
    ("shoulder", -3.0),
    ("elbow", 2.5),
    ("wrist_pitch", -5.0),
];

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
    let (code, r, err) = calibrate(
        &config,
        &[
            "--sim-bias",
            "base=4,shoulder=-3,elbow=2.5,wrist_pitch=-5",
            "--write",
        ],
    );
    assert_eq!(code, Some(0), "{r}\n{err}");
    for (joint, truth) in BIAS {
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
    for (joint, truth) in BIAS {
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
    assert!(
        refusals
            .iter()
            .any(|x| x.as_str().unwrap().contains("residual")),
        "{r}"
    );
    assert!(err.contains("not written"), "{err}");
    assert_eq!(std::fs::read_to_string(&config).unwrap(), before);
    assert!(!dir.path().join("visarm.toml.bak").exists());
}
