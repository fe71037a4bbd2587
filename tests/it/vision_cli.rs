//! `visarm detect`: the JSON contract on a rendered survey frame (against its truth.json),
//! pixel-only detection with --whole-image, and clear refusals (exit 2) for bad images.

use assert_cmd::Command;
use serde_json::Value;

fn visarm() -> Command {
    Command::cargo_bin("visarm").unwrap()
}

fn render(dir: &std::path::Path, seed: &str) -> std::path::PathBuf {
    visarm()
        .args(["sim", "render", "--seed", seed, "--cubes", "6", "--out"])
        .arg(dir)
        .assert()
        .success();
    dir.to_path_buf()
}

pub fn detect_json(args: &[&str], image: &std::path::Path) -> Value {
    let out = visarm()
        .args(["detect", "--json", "--image"])
        .arg(image)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn detect_reports_the_board_and_every_cube_in_robot_millimetres() {
    let dir = tempfile::tempdir().unwrap();
    let scene = render(dir.path(), "11");
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(scene.join("truth.json")).unwrap()).unwrap();
    let report = detect_json(&[], &scene.join("frame.png"));
    assert_eq!(report["workspace_found"], true);
    assert!(report["corners_used"].as_u64().unwrap() >= 12);
    assert!(report["reprojection_rms_px"].as_f64().unwrap() < 1.0);
    let found = report["detections"].as_array().unwrap();
    let cubes = truth["cubes"].as_array().unwrap();
    assert_eq!(found.len(), cubes.len(), "{report}");
    for c in cubes {
        let want: Vec<f64> = serde_json::from_value(c["robot_mm"].clone()).unwrap();
        let hit = found.iter().any(|d| {
            let got: Vec<f64> = serde_json::from_value(d["robot_mm"].clone()).unwrap();
            d["color"] == c["color"] && (got[0] - want[0]).hypot(got[1] - want[1]) < 3.0
        });
        assert!(hit, "{} cube at {want:?} not found in {report}", c["color"]);
    }
    for d in found {
        for key in ["pixel", "area_px", "yaw_deg"] {
            assert!(!d[key].is_null(), "{key} missing in {d}");
        }
    }
}

#[test]
fn whole_image_detection_gives_pixels_and_no_robot_position() {
    let dir = tempfile::tempdir().unwrap();
    let scene = render(dir.path(), "12");
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(scene.join("truth.json")).unwrap()).unwrap();
    let report = detect_json(&["--whole-image"], &scene.join("frame.png"));
    assert_eq!(report["workspace_found"], false);
    let found = report["detections"].as_array().unwrap();
    assert_eq!(found.len(), 6, "{report}");
    for c in truth["cubes"].as_array().unwrap() {
        let p: Vec<f64> = serde_json::from_value(c["pixel"].clone()).unwrap();
        // The top-face centroid in the image is near the projected top centre.
        assert!(
            found.iter().any(|d| {
                let q: Vec<f64> = serde_json::from_value(d["pixel"].clone()).unwrap();
                d["color"] == c["color"]
                    && d["robot_mm"].is_null()
                    && (q[0] - p[0]).hypot(q[1] - p[1]) < 6.0
            }),
            "{} at {p:?} not in {report}",
            c["color"]
        );
    }
}

#[test]
fn an_unreadable_or_wrongly_sized_image_is_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"not an image").unwrap();
    let out = visarm()
        .args(["detect", "--image"])
        .arg(&junk)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a readable image"));
    let out = visarm()
        .args(["detect", "--image"])
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/data/opencv-left/left01.jpg"
        ))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("640x480"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_cold_start_finds_the_board_under_a_base_bias_by_turning_the_prediction() {
    // A 6 deg base bias turns the view about the base axis: FK's prediction misses the board,
    // and with cubes on it the whole-grid finder fails too. The sweep finds it.
    for seed in ["1", "4"] {
        let dir = tempfile::tempdir().unwrap();
        visarm()
            .args([
                "sim",
                "render",
                "--seed",
                seed,
                "--cubes",
                "6",
                "--sim-bias",
                "base=6",
            ])
            .arg("--out")
            .arg(dir.path())
            .assert()
            .success();
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("truth.json")).unwrap())
                .unwrap();
        let report = detect_json(&[], &dir.path().join("frame.png"));
        assert_eq!(report["workspace_found"], true, "seed {seed}: {report}");
        let found = report["detections"].as_array().unwrap();
        for c in truth["cubes"].as_array().unwrap() {
            let want: Vec<f64> = serde_json::from_value(c["robot_mm"].clone()).unwrap();
            let hit = found.iter().any(|d| {
                let got: Vec<f64> = serde_json::from_value(d["robot_mm"].clone()).unwrap();
                d["color"] == c["color"] && (got[0] - want[0]).hypot(got[1] - want[1]) < 3.0
            });
            assert!(
                hit,
                "seed {seed}: {} cube at {want:?} not in {report}",
                c["color"]
            );
        }
    }
}

#[test]
fn a_cold_start_finds_the_board_a_bent_bracket_and_a_pitch_bias_push_off_the_prediction() {
    // A bracket rolled 3 deg and pitch/elbow biases put the board far below FK's prediction,
    // its near rows cut off by the frame's edge and the fingers over it: no base turn of the
    // prediction meets it (seen: a sort faulted at its first survey, "only 2 of 75 board
    // corners"). A pitch turn does; the cubes then lie where the simulator put them.
    let dir = tempfile::tempdir().unwrap();
    let shipped =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/visarm.toml"))
            .unwrap();
    let nominal =
        "mount_error = { translation_mm = [0.0, 0.0, 0.0], rotation_rpy_deg = [0.0, 0.0, 0.0] }";
    assert!(shipped.contains(nominal));
    let bent = shipped.replace(
        nominal,
        "mount_error = { translation_mm = [0.0, 0.0, 0.0], rotation_rpy_deg = [3.0, 0.0, 0.0] }",
    );
    let config = dir.path().join("visarm.toml");
    std::fs::write(&config, &bent).unwrap();
    let without_pitch_turns = dir.path().join("no-pitch.toml");
    std::fs::write(
        &without_pitch_turns,
        bent.replace("cold_pitch_sweep_deg = 9.0", "cold_pitch_sweep_deg = 0.0"),
    )
    .unwrap();
    let out = dir.path().join("frame");
    visarm()
        .arg("--config")
        .arg(&config)
        .args(["sim", "render", "--seed", "3", "--cubes", "6"])
        .args(["--sim-bias", "wrist_pitch=6,elbow=3", "--out"])
        .arg(&out)
        .assert()
        .success();
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    let frame = out.join("frame.png");
    let detect = |config: &std::path::Path| {
        let out = visarm()
            .arg("--config")
            .arg(config)
            .args(["detect", "--json", "--image"])
            .arg(&frame)
            .output()
            .unwrap();
        let report: Value = serde_json::from_slice(&out.stdout).unwrap();
        (out.status.code(), report)
    };
    // The base turns alone do not find it: exit 6, as for a board not in view.
    let (code, blind) = detect(&without_pitch_turns);
    assert_eq!(code, Some(6), "{blind}");
    let (code, report) = detect(&config);
    assert_eq!(code, Some(0), "{report}");
    assert_eq!(report["workspace_found"], true, "{report}");
    let found = report["detections"].as_array().unwrap();
    let mut placed = 0;
    for c in truth["cubes"].as_array().unwrap() {
        let want: Vec<f64> = serde_json::from_value(c["robot_mm"].clone()).unwrap();
        let near = found.iter().any(|d| {
            let got: Vec<f64> = serde_json::from_value(d["robot_mm"].clone()).unwrap();
            d["color"] == c["color"] && (got[0] - want[0]).hypot(got[1] - want[1]) < 3.0
        });
        // Every cube detected lies within 3 mm of its truth; one the frame's edge or the
        // fingers hide need not be found.
        placed += usize::from(near);
    }
    for d in found {
        let got: Vec<f64> = serde_json::from_value(d["robot_mm"].clone()).unwrap();
        let true_one = truth["cubes"].as_array().unwrap().iter().any(|c| {
            let want: Vec<f64> = serde_json::from_value(c["robot_mm"].clone()).unwrap();
            d["color"] == c["color"] && (got[0] - want[0]).hypot(got[1] - want[1]) < 3.0
        });
        assert!(true_one, "a detection off every true cube: {d} in {report}");
    }
    assert!(placed >= 4, "{placed} of 6 cubes found: {report}");
}
