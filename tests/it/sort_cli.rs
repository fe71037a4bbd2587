//! `visarm sort --sim --headless` end to end with the real vision pipeline, and `visarm replay`
//! of what it recorded.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_visarm");
const CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/visarm.toml");

fn visarm(config: &str, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(["--config", config])
        .args(args)
        .output()
        .unwrap()
}

fn sort(config: &str, extra: &[&str]) -> (Option<i32>, Value) {
    let mut args = vec!["sort", "--sim", "--headless", "--json"];
    args.extend_from_slice(extra);
    let out = visarm(config, &args);
    let report: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "no JSON report ({e}): {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code(), report)
}

fn n(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn a_headless_run_sorts_every_cube_and_reports_against_the_truth() {
    let (code, r) = sort(CONFIG, &["--seed", "3", "--cubes", "4"]);
    assert_eq!(code, Some(0), "{r}");
    for key in [
        "cubes_total",
        "cubes_sorted_correctly",
        "cubes_misplaced",
        "cubes_left",
        "grasp_attempts",
        "first_try_successes",
        "verify_false_positives",
        "verify_false_negatives",
    ] {
        assert!(r[key].is_u64(), "{key} in {r}");
    }
    assert_eq!(n(&r, "cubes_total"), 4);
    assert_eq!(n(&r, "cubes_sorted_correctly"), 4, "{r}");
    assert_eq!(n(&r, "cubes_misplaced") + n(&r, "cubes_left"), 0, "{r}");
    assert_eq!(n(&r, "verify_false_positives"), 0, "{r}");
    assert_eq!(n(&r, "verify_false_negatives"), 0, "{r}");
    let err = &r["localization_error_mm"];
    assert!(err["mean"].as_f64().unwrap() <= 2.0, "{r}");
    assert!(err["max"].as_f64().unwrap() <= 5.0, "{r}");
    // Simulated time is deterministic: the run stays within 25 % of the firmware's own time
    // for the moves it made (the rest is splitting, settling and looking).
    let sim_s = r["sim_time_s"].as_f64().unwrap();
    let limit_s = r["firmware_limit_s"].as_f64().unwrap();
    assert!(limit_s > 0.0 && sim_s >= limit_s, "{r}");
    assert!(sim_s <= 1.25 * limit_s, "{r}");
    assert!(r["faults"].as_array().unwrap().is_empty());
    let cubes = r["cubes"].as_array().unwrap();
    assert_eq!(cubes.len(), 4);
    assert!(
        cubes
            .iter()
            .all(|c| c["result"] == "sorted" && c["attempts"].as_u64() >= Some(1))
    );
}

#[test]
fn a_controller_reset_stops_the_run_with_a_report_and_exit_5() {
    let (code, r) = sort(
        CONFIG,
        &[
            "--seed",
            "3",
            "--cubes",
            "2",
            "--sim-faults",
            "reset-during-set",
        ],
    );
    assert_eq!(code, Some(5), "{r}");
    let faults = r["faults"].as_array().unwrap();
    assert!(!faults.is_empty(), "{r}");
    assert!(faults[0].as_str().unwrap().contains("reset"), "{r}");
    assert_eq!(n(&r, "cubes_left"), 2, "{r}");
}

/// The shipped config with the base's offset set.
fn config_with_base_offset(dir: &Path, offset_deg: f64) -> String {
    let text = std::fs::read_to_string(CONFIG).unwrap();
    let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
    doc["joints"]["base"]["offset_deg"] = toml_edit::value(offset_deg);
    let path = dir.join("visarm.toml");
    std::fs::write(&path, doc.to_string()).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn a_base_bias_spoils_the_run_and_the_same_offset_restores_it() {
    let args = ["--seed", "3", "--cubes", "3", "--sim-bias", "base=6"];
    let (_, biased) = sort(CONFIG, &args);
    let spoiled = n(&biased, "cubes_sorted_correctly") < 3 || n(&biased, "first_try_successes") < 3;
    assert!(spoiled, "a 6 deg base bias went unnoticed: {biased}");
    let dir = tempfile::tempdir().unwrap();
    let tuned = config_with_base_offset(dir.path(), 6.0);
    let (code, restored) = sort(&tuned, &args);
    assert_eq!(code, Some(0), "{restored}");
    assert_eq!(n(&restored, "cubes_sorted_correctly"), 3, "{restored}");
    assert_eq!(n(&restored, "first_try_successes"), 3, "{restored}");
}

#[test]
fn a_skipped_cube_is_reported_with_its_reason() {
    // Offset 6 with no room to drop beside the green bin's point: green cannot be placed.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(config_with_base_offset(dir.path(), 6.0)).unwrap();
    let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
    doc["pick"]["bin_drop_radius_mm"] = toml_edit::value(0.0);
    let path = dir.path().join("visarm.toml");
    std::fs::write(&path, doc.to_string()).unwrap();
    let (_, r) = sort(path.to_str().unwrap(), &["--seed", "3", "--cubes", "3"]);
    let cubes = r["cubes"].as_array().unwrap();
    let green = cubes.iter().find(|c| c["color"] == "green").unwrap();
    assert_eq!(green["result"], "skipped", "{r}");
    let reason = green["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("out of reach"), "{r}");
    for c in cubes.iter().filter(|c| c["result"] == "sorted") {
        assert!(c.get("reason").is_none(), "{r}");
    }
}

#[test]
fn the_original_motion_takes_far_longer_per_cube() {
    let (_, planned) = sort(CONFIG, &["--seed", "7", "--cubes", "2"]);
    let (_, original) = sort(
        CONFIG,
        &["--seed", "7", "--cubes", "2", "--motion", "original"],
    );
    let t = |r: &Value| r["sim_time_s"].as_f64().unwrap();
    assert!(
        t(&original) >= 3.0 * t(&planned),
        "original {} s vs planned {} s",
        t(&original),
        t(&planned)
    );
}

#[test]
fn a_recorded_run_replays_frame_for_frame() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("session");
    let rec = rec.to_str().unwrap();
    let (code, _) = sort(CONFIG, &["--seed", "3", "--cubes", "1", "--record", rec]);
    assert_eq!(code, Some(0));
    for f in [
        "config.toml",
        "detections.jsonl",
        "transcript.jsonl",
        "events.jsonl",
    ] {
        assert!(Path::new(rec).join(f).is_file(), "{f}");
    }
    let transcript = std::fs::read_to_string(Path::new(rec).join("transcript.jsonl")).unwrap();
    assert!(transcript.contains("\"dir\":\"tx\"") && transcript.contains("SET "));
    let out = visarm(CONFIG, &["replay", rec, "--headless", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(n(&v, "frames") >= 2, "{v}");
    assert_eq!(v["frames"], v["frames_matching"], "{v}");
    // A cut-off detections file is named with its line.
    let path = Path::new(rec).join("detections.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() - 7]).unwrap();
    let out = visarm(CONFIG, &["replay", rec, "--headless", "--json"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("detections.jsonl:"), "{err}");
}

#[test]
fn a_real_rig_run_uses_the_port_and_the_camera_and_reports_what_the_engine_saw() {
    // The simulated firmware on a pty stands in for the Uno; a still survey frame for the
    // camera. Nothing physical moves, so every grasp check sees empty jaws: each cube is tried
    // the configured number of times and reported as failed, with the reason.
    let frames = crate::support::survey_frame_dir(7, 2);
    let device = crate::support::Device::spawn(0.02, &[]);
    let out = Command::new(BIN)
        .args(["--config", CONFIG, "sort", "--headless", "--json"])
        .args([
            "--port",
            &device.path,
            "--time-scale",
            "0.02",
            "--max-retries",
            "2",
        ])
        .arg("--camera")
        .arg(frames.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(n(&r, "cubes_seen"), 2, "{r}");
    assert_eq!(n(&r, "cubes_placed"), 0, "{r}");
    assert_eq!(n(&r, "grasp_attempts"), 4, "{r}");
    for c in r["cubes"].as_array().unwrap() {
        assert_eq!(c["result"], "failed", "{r}");
        assert!(c["reason"].as_str().unwrap().contains("not held"), "{r}");
    }
    let received = device.received();
    assert!(
        received.iter().any(|l| l == "SET -6 29 77 90 -10 0"),
        "the survey pose went to the arm: {received:?}"
    );
    assert!(r["firmware_limit_s"].as_f64().unwrap() > 0.0, "{r}");
}

#[test]
fn sim_flags_are_refused_on_a_real_rig_and_a_backend_is_required() {
    let out = visarm(
        CONFIG,
        &[
            "sort",
            "--headless",
            "--port",
            "/dev/null",
            "--camera",
            "/tmp",
            "--seed",
            "3",
        ],
    );
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seed describes the simulator"));
    let out = visarm(CONFIG, &["sort", "--headless"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--sim"),
        "{out:?}"
    );
    let out = visarm(CONFIG, &["sort", "--headless", "--port", "/dev/null"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "--port without --camera: {out:?}"
    );
}

#[test]
fn with_our_firmware_in_the_simulator_a_cube_takes_a_fraction_of_the_time() {
    let text = std::fs::read_to_string(CONFIG).unwrap();
    // Only the simulated board changes: the driver's HELLO finds our firmware by itself.
    let ours = text.replacen("firmware = \"original\"", "firmware = \"visarm\"", 1);
    assert!(
        ours.contains("\nfirmware = \"visarm\"") && ours.contains("\nprotocol = \"detect\""),
        "[sim] firmware set, [firmware] protocol the shipped detect"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ours.toml");
    std::fs::write(&path, ours).unwrap();
    let args = ["--seed", "3", "--cubes", "2"];
    let rec = dir.path().join("session");
    let rec = rec.to_str().unwrap();
    let (code, r) = sort(
        path.to_str().unwrap(),
        &[&args[..], &["--record", rec]].concat(),
    );
    assert_eq!(code, Some(0), "{r}");
    assert_eq!(n(&r, "cubes_sorted_correctly"), 2, "{r}");
    assert_eq!(n(&r, "first_try_successes"), 2, "{r}");
    let per_cube = r["time_per_cube_sorted_s"].as_f64().unwrap();
    assert!(per_cube <= 8.0, "{per_cube} s of arm time per cube");
    // The session told again from its recording: the same actions and the same lines.
    let transcript = std::fs::read_to_string(Path::new(rec).join("transcript.jsonl")).unwrap();
    assert!(transcript.contains("MOVE ") && !transcript.contains("SET "));
    let out = visarm(
        path.to_str().unwrap(),
        &["replay", rec, "--headless", "--json"],
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["actions"], v["actions_matching"], "{v}");
    assert_eq!(v["lines"], v["lines_matching"], "{v}");
    let (_, original) = sort(CONFIG, &args);
    let theirs = original["time_per_cube_sorted_s"].as_f64().unwrap();
    assert!(
        theirs > 3.0 * per_cube,
        "original {theirs} s vs ours {per_cube} s per cube"
    );
}
