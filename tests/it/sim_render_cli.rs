//! `visarm sim render`: writes frame.png (1280x720) and truth.json with the contract's keys; every
//! cube's pixel lies on that cube's colour in the image.

use crate::support::*;
use assert_cmd::Command;
use opencv::prelude::*;

fn visarm() -> Command {
    Command::cargo_bin("visarm").unwrap()
}

#[test]
fn render_writes_the_frame_and_its_truth() {
    let config = config();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scene");
    visarm()
        .args(["sim", "render", "--seed", "7", "--cubes", "6", "--out"])
        .arg(&out)
        .assert()
        .success();
    let img = opencv::imgcodecs::imread_def(out.join("frame.png").to_str().unwrap()).unwrap();
    assert_eq!((img.cols(), img.rows(), img.channels()), (1280, 720, 3));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    let q: Vec<f64> = serde_json::from_value(truth["joints_deg"].clone()).unwrap();
    assert_eq!(q, config.poses.survey_deg.to_vec());
    let k: Vec<Vec<f64>> = serde_json::from_value(truth["camera_matrix"].clone()).unwrap();
    assert_eq!(k[0][0], config.camera.fx_px);
    assert_eq!(k[1][2], config.camera.cy_px);
    let d: Vec<f64> = serde_json::from_value(truth["dist_coeffs"].clone()).unwrap();
    assert_eq!(d, config.camera.distortion.to_vec());
    let cubes = truth["cubes"].as_array().unwrap();
    assert_eq!(cubes.len(), 6);
    let mut hsv = opencv::core::Mat::default();
    opencv::imgproc::cvt_color_def(&img, &mut hsv, opencv::imgproc::COLOR_BGR2HSV).unwrap();
    for c in cubes {
        let color = c["color"].as_str().unwrap();
        let p: Vec<f64> = serde_json::from_value(c["robot_mm"].clone()).unwrap();
        assert!(
            (p[2] - config.sim.as_ref().unwrap().cube_size_mm).abs() < 1e-9,
            "top face height"
        );
        assert!(c["yaw_deg"].as_f64().unwrap().abs() <= 45.0);
        let px: Vec<f64> = serde_json::from_value(c["pixel"].clone()).unwrap();
        let at = hsv_at(&hsv, px[0].round() as i32, px[1].round() as i32);
        assert!(
            in_class(&config, color, at),
            "{color} cube's pixel {px:?} shows HSV {at:?}"
        );
    }
}

#[test]
fn light_joints_and_bias_flags_change_the_frame() {
    let dir = tempfile::tempdir().unwrap();
    let render = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        visarm()
            .args(["sim", "render", "--seed", "2", "--cubes", "2", "--out"])
            .arg(&out)
            .args(extra)
            .assert()
            .success();
        (
            std::fs::read(out.join("frame.png")).unwrap(),
            serde_json::from_str::<serde_json::Value>(
                &std::fs::read_to_string(out.join("truth.json")).unwrap(),
            )
            .unwrap(),
        )
    };
    let (base_png, base) = render("base", &[]);
    let (again_png, _) = render("again", &[]);
    assert_eq!(base_png, again_png, "same seed, same PNG");
    let (dim_png, _) = render("dim", &["--light", "0.4"]);
    assert_ne!(base_png, dim_png);
    let (_, biased) = render("biased", &["--sim-bias", "base=6,shoulder=-2"]);
    let t0 = base["true_joints_deg"].as_array().unwrap()[0]
        .as_f64()
        .unwrap();
    let t1 = biased["true_joints_deg"].as_array().unwrap()[0]
        .as_f64()
        .unwrap();
    assert!((t0 - t1 - 6.0).abs() < 0.5, "{t0} {t1}");
    let (_, moved) = render("moved", &["--joints", "-10,25,70,85,-10"]);
    assert_eq!(moved["joints_deg"][0].as_f64(), Some(-10.0));
}

#[test]
fn bad_flags_are_refused_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (vec!["--light", "9"], "--light"),
        (vec!["--sim-bias", "knee=3"], "not an arm joint"),
        (vec!["--sim-bias", "base=40"], "-15..15"),
        (vec!["--cubes", "60"], "0..12"),
        (vec!["--joints", "1,2"], "joint angles"),
    ] {
        let out = visarm()
            .args(["sim", "render", "--out"])
            .arg(dir.path())
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}
