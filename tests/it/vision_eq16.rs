//! `[vision] position_method`: the paper's equation-16 correction of the whole blob's centroid
//! against our top-face measurement, on the same simulated survey frames and their truth. Both
//! find every cube with its colour; the top face keeps the bounds (mean <= 2 mm, max
//! <= 5 mm) and equation 16 is measurably worse (the point of keeping it: the comparison).
//! `--no-capture` shows both methods' figures.

use crate::support::*;
use crate::vision_cli::detect_json;
use crate::vision_detect::{Case, Outcome, nominal_six_cubes, run_case};
use assert_cmd::Command;
use serde_json::Value;
use visarm::config::{Config, JointBiasDeg, PositionMethod};

fn with_method(method: PositionMethod) -> Config {
    let mut config = config();
    config.vision.position_method = method;
    config
}

/// xy errors (mm) of every cube over `cases`, after checking that each frame found every cube
/// with its colour and nothing else.
fn errors(config: &Config, cases: &[Case]) -> Vec<f64> {
    let mut all = Vec::new();
    let mut failures = Vec::new();
    for case in cases {
        let Outcome {
            report,
            errors_mm,
            missed,
            extra,
            ..
        } = run_case(config, case);
        if !missed.is_empty() || extra > 0 || !report.workspace_found {
            failures.push(format!(
                "seed {}: missed {missed:?}, {extra} extra, board found {}",
                case.seed, report.workspace_found
            ));
        }
        all.extend(errors_mm);
    }
    assert!(
        failures.is_empty(),
        "{}: {}",
        config.vision.position_method.name(),
        failures.join("\n")
    );
    all
}

fn mean_max(e: &[f64]) -> (f64, f64) {
    (
        e.iter().sum::<f64>() / e.len() as f64,
        e.iter().copied().fold(0.0, f64::max),
    )
}

#[test]
fn eq16_finds_every_cube_but_places_them_worse_than_the_top_face_over_ten_seeds() {
    let cases = nominal_six_cubes();
    let top = errors(&with_method(PositionMethod::TopFace), &cases);
    let eq16 = errors(&with_method(PositionMethod::Eq16), &cases);
    assert_eq!(top.len(), 6 * cases.len());
    assert_eq!(eq16.len(), top.len());
    let (top_mean, top_max) = mean_max(&top);
    let (eq16_mean, eq16_max) = mean_max(&eq16);
    eprintln!(
        "{} cubes over {} frames: top_face xy error mean {top_mean:.2} mm, max {top_max:.2} mm; \
         eq16 mean {eq16_mean:.2} mm, max {eq16_max:.2} mm",
        top.len(),
        cases.len()
    );
    assert!(top_mean <= 2.0, "top_face mean xy error {top_mean:.2} mm");
    assert!(top_max <= 5.0, "top_face max xy error {top_max:.2} mm");
    assert!(
        eq16_mean > top_mean,
        "eq16 mean {eq16_mean:.2} mm is not above top_face's {top_mean:.2} mm"
    );
}

#[test]
fn an_absent_position_method_is_the_top_face_and_eq16_moves_centroids_up_the_image() {
    // Configs written before the keys (old recordings) load with the current behaviour.
    let text = std::fs::read_to_string("config/visarm.toml").unwrap();
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("position_method") && !l.starts_with("eq16_max_err_mm"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(old, text);
    let config = Config::parse(&old, std::path::Path::new("old.toml")).unwrap();
    assert_eq!(config.vision.position_method, PositionMethod::TopFace);
    assert_eq!(config.vision.eq16_max_err_mm, 10.0);

    // The correction matters: with max_err 0 the eq16 positions are the plain centroid's; on
    // the same frame the corrected ones lie up the image from them, by at most max_err.
    let case = Case {
        seed: 3,
        cubes: 6,
        light: 1.0,
        distractors: false,
        bias: JointBiasDeg::default(),
    };
    let mut plain = with_method(PositionMethod::Eq16);
    plain.vision.eq16_max_err_mm = 0.0;
    let a = run_case(&plain, &case).report.detections;
    let b = run_case(&with_method(PositionMethod::Eq16), &case)
        .report
        .detections;
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p.color, q.color);
        assert!(q.pixel[1] < p.pixel[1] + 0.5, "{p:?} -> {q:?}");
    }
    let moved = a
        .iter()
        .zip(&b)
        .map(|(p, q)| {
            let (p, q) = (p.robot_mm.unwrap(), q.robot_mm.unwrap());
            (p[0] - q[0]).hypot(p[1] - q[1])
        })
        .fold(0.0, f64::max);
    assert!(
        moved > 1.0 && moved <= 10.0 + 1e-9,
        "equation 16 moved a cube by {moved:.2} mm"
    );
}

fn xy(d: &Value) -> [f64; 2] {
    let v: Vec<f64> = serde_json::from_value(d["robot_mm"].clone()).unwrap();
    [v[0], v[1]]
}

#[test]
fn the_detect_position_flag_overrides_the_config() {
    let dir = tempfile::tempdir().unwrap();
    Command::cargo_bin("visarm")
        .unwrap()
        .args(["sim", "render", "--seed", "11", "--cubes", "6", "--out"])
        .arg(dir.path())
        .assert()
        .success();
    let frame = dir.path().join("frame.png");
    let default = detect_json(&[], &frame);
    let top = detect_json(&["--position", "top-face"], &frame);
    let eq16 = detect_json(&["--position", "eq16"], &frame);
    assert_eq!(default, top, "the shipped config measures top faces");
    let (t, e) = (
        top["detections"].as_array().unwrap(),
        eq16["detections"].as_array().unwrap(),
    );
    assert_eq!(t.len(), 6, "{top}");
    assert_eq!(e.len(), t.len(), "{eq16}");
    // The same cubes, in the same order, placed differently.
    let mut moved: f64 = 0.0;
    for (a, b) in t.iter().zip(e) {
        assert_eq!(a["color"], b["color"]);
        let (p, q) = (xy(a), xy(b));
        moved = moved.max((p[0] - q[0]).hypot(p[1] - q[1]));
    }
    assert!(
        moved > 1.0,
        "eq16 placed every cube within 1 mm of its top face"
    );
    let out = Command::cargo_bin("visarm")
        .unwrap()
        .args(["detect", "--position", "centroid", "--image"])
        .arg(&frame)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
