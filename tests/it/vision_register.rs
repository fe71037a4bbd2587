//! `visarm register` through the real binary: on the simulator (the arm moved to the survey
//! pose through the bus, a simulated frame) and on a photo (`--image`), with both registration
//! methods; the camera position it reports against the simulator's truth; exit 6 and a reason
//! when the board is not found, exit 2 for bad input.

use crate::support::*;
use assert_cmd::Command;
use nalgebra::Point3;
use serde_json::Value;
use std::path::{Path, PathBuf};
use visarm::config::Config;
use visarm::sim::render::Renderer;
use visarm::vision::VisionPipeline;

fn visarm() -> Command {
    Command::cargo_bin("visarm").unwrap()
}

/// The shipped config with ArUco registration and the markers printed, as a file in `dir`.
fn aruco_config_file(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string("config/visarm.toml").unwrap();
    let text = text
        .replace("method = \"checkerboard\"", "method = \"aruco\"")
        .replace("markers = false ", "markers = true ");
    let path = dir.join("aruco.toml");
    std::fs::write(&path, text).unwrap();
    let config = Config::load(&path).unwrap();
    assert_eq!(config.workspace.method.name(), "aruco");
    assert!(config.sim.unwrap().render.markers);
    path
}

/// Runs `visarm [--config C] register --json ARGS`: exit code and the JSON printed.
fn register(config: Option<&Path>, args: &[&str]) -> (i32, Value, String) {
    let mut cmd = visarm();
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    let out = cmd
        .args(["register", "--json"])
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let json = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON on stdout ({e}): {stderr}"));
    (out.status.code().unwrap(), json, stderr)
}

fn xyz(v: &Value) -> Point3<f64> {
    let p: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
    Point3::new(p[0], p[1], p[2])
}

/// The report's shape: found, the method, every corner of the outline inside the image.
fn assert_found(report: &Value, method: &str, corners: u64) {
    assert_eq!(report["found"], true, "{report}");
    assert_eq!(report["method"], method, "{report}");
    assert_eq!(report["corners_used"].as_u64(), Some(corners), "{report}");
    assert!(
        report["reprojection_rms_px"].as_f64().unwrap() < 0.5,
        "{report}"
    );
    let outline = report["board_outline_px"].as_array().unwrap();
    assert_eq!(outline.len(), 4);
    for p in outline {
        let [u, v]: [f64; 2] = serde_json::from_value(p.clone()).unwrap();
        assert!(
            (0.0..1280.0).contains(&u) && (0.0..720.0).contains(&v),
            "{p}"
        );
    }
}

#[test]
fn on_the_simulator_the_arm_goes_to_the_survey_pose_and_the_empty_board_is_found() {
    let (code, report, stderr) = register(None, &[]);
    assert_eq!(code, 0, "{stderr}");
    assert_found(&report, "checkerboard", 45);
    // The camera is near where FK and the mount put it at the survey pose (the simulated
    // shoulder sags a few millimetres under the camera, so not exactly there).
    let config = config();
    let fk = VisionPipeline::new(&config)
        .unwrap()
        .fk_pose(&config.poses.survey_deg)
        .inverse()
        * Point3::origin();
    let seen = xyz(&report["camera_in_board_mm"]);
    assert!((seen - fk).norm() < 20.0, "camera at {seen}, FK says {fk}");
}

#[test]
fn aruco_on_the_simulator_finds_every_marker_even_with_cubes_on_the_board() {
    let dir = tempfile::tempdir().unwrap();
    let config = aruco_config_file(dir.path());
    let (code, report, stderr) = register(Some(&config), &["--cubes", "6"]);
    assert_eq!(code, 0, "{stderr}");
    assert_found(&report, "aruco", 24);
    // The checkerboard finder needs the board empty: the same scene is not found.
    let (code, report, stderr) = register(None, &["--cubes", "6"]);
    assert_eq!(code, 6, "{report}");
    assert_eq!(report["found"], false);
    assert!(
        report["reason"].as_str().unwrap().contains("chessboard"),
        "{report}"
    );
    assert!(stderr.contains("the board was not found"), "{stderr}");
}

/// Where the simulated camera truly was for a rendered frame, in the board frame.
fn true_camera_in_board(config: &Config, truth: &Value) -> Point3<f64> {
    let q: [f64; 5] = serde_json::from_value(truth["true_joints_deg"].clone()).unwrap();
    let cam_to_robot = Renderer::new(config).unwrap().camera_pose(&q);
    let board_to_robot = visarm::workspace::BoardGeometry::from_config(&config.board).to_robot;
    board_to_robot.inverse() * cam_to_robot * Point3::origin()
}

#[test]
fn a_photo_is_registered_where_the_camera_truly_was_with_both_methods() {
    let dir = tempfile::tempdir().unwrap();
    let aruco = aruco_config_file(dir.path());
    for (config_path, method, corners) in [
        (PathBuf::from("config/visarm.toml"), "checkerboard", 45),
        (aruco, "aruco", 24),
    ] {
        let out = dir.path().join(method);
        visarm()
            .arg("--config")
            .arg(&config_path)
            .args(["sim", "render", "--seed", "5", "--cubes", "0", "--out"])
            .arg(&out)
            .assert()
            .success();
        let image = out.join("frame.png");
        let (code, report, stderr) =
            register(Some(&config_path), &["--image", image.to_str().unwrap()]);
        assert_eq!(code, 0, "{method}: {stderr}");
        assert_found(&report, method, corners);
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap())
                .unwrap();
        let config = Config::load(&config_path).unwrap();
        let want = true_camera_in_board(&config, &truth);
        let seen = xyz(&report["camera_in_board_mm"]);
        eprintln!(
            "{method}: camera {:.2} mm from the truth",
            (seen - want).norm()
        );
        assert!(
            (seen - want).norm() < 1.5,
            "{method}: camera at {seen}, truly at {want}"
        );
    }
}

#[test]
fn a_photo_without_the_board_exits_6_with_the_reason_and_a_wrong_size_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let blank = dir.path().join("blank.png");
    let grey = opencv::core::Mat::new_rows_cols_with_default(
        720,
        1280,
        opencv::core::CV_8UC3,
        opencv::core::Scalar::all(128.0),
    )
    .unwrap();
    opencv::imgcodecs::imwrite_def(blank.to_str().unwrap(), &grey).unwrap();
    let aruco = aruco_config_file(dir.path());
    let (code, report, _) = register(Some(&aruco), &["--image", blank.to_str().unwrap()]);
    assert_eq!(code, 6, "{report}");
    assert_eq!(report["found"], false);
    assert_eq!(report["method"], "aruco");
    assert!(
        report["reason"]
            .as_str()
            .unwrap()
            .contains("ArUco markers found"),
        "{report}"
    );

    let small = dir.path().join("small.png");
    let tiny = opencv::core::Mat::new_rows_cols_with_default(
        48,
        64,
        opencv::core::CV_8UC3,
        opencv::core::Scalar::all(128.0),
    )
    .unwrap();
    opencv::imgcodecs::imwrite_def(small.to_str().unwrap(), &tiny).unwrap();
    let out = visarm()
        .args(["register", "--image", small.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("calibrated at 1280x720"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
