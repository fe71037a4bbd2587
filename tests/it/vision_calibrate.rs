//! `visarm calibrate`: OpenCV's own left01-14 photographs give OpenCV's known result, simulated
//! views recover the renderer's intrinsics within 1 %, bad folders are refused (exit 2) and
//! `--write` stores the result with the config's comments kept.

use crate::support::*;
use assert_cmd::Command;
use opencv::prelude::*;
use serde_json::Value;
use std::path::PathBuf;
use visarm::sim::render::Renderer;
use visarm::sim::world::World;
use visarm::vision::calibrate::{Pattern, View, calibrate};

fn visarm() -> Command {
    Command::cargo_bin("visarm").unwrap()
}

fn left_photos() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/opencv-left"
    ))
}

#[test]
fn opencv_left_photos_give_opencvs_result() {
    let out = visarm()
        .args([
            "calibrate",
            "--pattern",
            "9x6",
            "--square-mm",
            "1",
            "--json",
            "--images",
        ])
        .arg(left_photos())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    let rms = r["rms_px"].as_f64().unwrap();
    assert!(
        (0.15..0.25).contains(&rms),
        "RMS {rms} px (OpenCV: about 0.2 with a 5x5 window)"
    );
    let k: Vec<Vec<f64>> = serde_json::from_value(r["camera_matrix"].clone()).unwrap();
    // OpenCV's sample calibration of these photos: fx ~ fy ~ 532.8, cx ~ 342.5, cy ~ 233.9 px.
    for (got, want) in [
        (k[0][0], 532.8),
        (k[1][1], 532.9),
        (k[0][2], 342.5),
        (k[1][2], 233.9),
    ] {
        assert!((got - want).abs() / want < 0.005, "{got} vs {want}");
    }
    assert_eq!(r["image_size"], serde_json::json!([640, 480]));
    assert_eq!(r["dist_coeffs"].as_array().unwrap().len(), 5);
    assert_eq!(
        r["views_used"].as_u64().unwrap() as usize + r["views_rejected"].as_array().unwrap().len(),
        13
    );
    assert_eq!(
        r["per_view"].as_array().unwrap().len(),
        r["views_used"].as_u64().unwrap() as usize
    );
}

#[test]
fn simulated_views_recover_the_renderers_intrinsics_within_one_percent() {
    let config = config();
    let sim = sim(&config);
    let world = World::empty(&config, &sim);
    let renderer = Renderer::new(&config).unwrap();
    let options = sim.render.clone();
    let s = config.poses.survey_deg;
    // The survey pose tilted and turned so the board is seen from several directions.
    let offsets: [[f64; 5]; 10] = [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [8.0, 0.0, 0.0, 0.0, 0.0],
        [-8.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 5.0, 0.0, -8.0, 0.0],
        [0.0, -5.0, 0.0, 8.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 12.0],
        [0.0, 0.0, 0.0, 0.0, -12.0],
        [5.0, 3.0, 0.0, -5.0, 8.0],
        [-5.0, -3.0, 0.0, 5.0, -8.0],
        [4.0, 0.0, 6.0, -6.0, -6.0],
    ];
    let views: Vec<View> = offsets
        .iter()
        .enumerate()
        .map(|(n, o)| {
            let q = std::array::from_fn(|i| s[i] + o[i]);
            let state = settled(&config, &sim, &q, n as u64);
            let frame = renderer.render(&world, &state, &options, n as u64);
            View {
                name: format!("view{n}"),
                gray: gray(&frame),
            }
        })
        .collect();
    let pattern = Pattern {
        cols: config.board.squares_x - 1,
        rows: config.board.squares_y - 1,
        square_mm: config.board.square_mm,
    };
    let r = calibrate(&views, pattern, &config.vision.calibration).unwrap();
    assert!(r.views_used >= 8, "{:?}", r.views_rejected);
    let c = &config.camera;
    let k = r.camera_matrix;
    for (name, got, want) in [
        ("fx", k[0][0], c.fx_px),
        ("fy", k[1][1], c.fy_px),
        ("cx", k[0][2], c.cx_px),
        ("cy", k[1][2], c.cy_px),
    ] {
        assert!(
            (got - want).abs() / want < 0.01,
            "{name}: {got:.2} vs {want:.2} (rms {:.3})",
            r.rms_px
        );
    }
    assert!(r.rms_px < 0.5, "{}", r.rms_px);
}

fn refused(dir: &std::path::Path) -> String {
    let out = visarm()
        .args([
            "calibrate",
            "--pattern",
            "9x6",
            "--square-mm",
            "1",
            "--images",
        ])
        .arg(dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_folders_are_refused_with_a_clear_error() {
    let empty = tempfile::tempdir().unwrap();
    assert!(refused(empty.path()).contains("no image files"));

    let junk = tempfile::tempdir().unwrap();
    std::fs::copy(
        left_photos().join("left01.jpg"),
        junk.path().join("left01.jpg"),
    )
    .unwrap();
    std::fs::write(junk.path().join("broken.png"), b"not a png").unwrap();
    let e = refused(junk.path());
    assert!(
        e.contains("broken.png") && e.contains("not a readable image"),
        "{e}"
    );

    let mixed = tempfile::tempdir().unwrap();
    std::fs::copy(left_photos().join("left01.jpg"), mixed.path().join("a.jpg")).unwrap();
    let big = opencv::core::Mat::zeros(720, 1280, opencv::core::CV_8UC3)
        .unwrap()
        .to_mat()
        .unwrap();
    opencv::imgcodecs::imwrite(
        mixed.path().join("b.png").to_str().unwrap(),
        &big,
        &opencv::core::Vector::new(),
    )
    .unwrap();
    let e = refused(mixed.path());
    assert!(
        e.contains("mixed image sizes") && e.contains("1280x720"),
        "{e}"
    );

    let blank = tempfile::tempdir().unwrap();
    for n in 0..3 {
        opencv::imgcodecs::imwrite(
            blank.path().join(format!("{n}.png")).to_str().unwrap(),
            &big,
            &opencv::core::Vector::new(),
        )
        .unwrap();
    }
    let e = refused(blank.path());
    assert!(
        e.contains("only 0 usable view") && e.contains("no 9x6 chessboard found"),
        "{e}"
    );

    let out = visarm()
        .args([
            "calibrate",
            "--pattern",
            "9by6",
            "--square-mm",
            "1",
            "--images",
        ])
        .arg(left_photos())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn write_stores_the_intrinsics_and_keeps_the_comments() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("visarm.toml");
    std::fs::copy("config/visarm.toml", &path).unwrap();
    let before = std::fs::read_to_string(&path).unwrap();
    visarm()
        .arg("--config")
        .arg(&path)
        .args([
            "calibrate",
            "--pattern",
            "9x6",
            "--square-mm",
            "1",
            "--write",
            "--images",
        ])
        .arg(left_photos())
        .assert()
        .success();
    let after = std::fs::read_to_string(&path).unwrap();
    let config = visarm::config::Config::load(&path).unwrap();
    assert_eq!(
        (config.camera.width_px, config.camera.height_px),
        (640, 480)
    );
    assert!(
        (config.camera.fx_px - 532.8).abs() < 2.0,
        "{}",
        config.camera.fx_px
    );
    assert!(after.contains("fps = 30                      # frames per second of the live stream"));
    assert!(after.contains("# OpenCV k1, k2, p1, p2, k3 (no tangential)"));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("visarm.toml.bak")).unwrap(),
        before
    );
    // Only the [camera] numbers changed.
    let changed = before
        .lines()
        .zip(after.lines())
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed <= 7, "{changed} lines changed");
}
