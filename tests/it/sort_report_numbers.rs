//! `visarm sort --sim --headless --json`: the report's numbers are the truth's, its time is
//! given per pick cycle and per cube sorted, a cube left on the board says why, a recording
//! that fails stops only the recording, and `--help` says what `--motion original` does.

use crate::support::{BIN, CONFIG, stderr, stdout};
use serde_json::Value;
use std::process::{Command, Output};

fn sort(extra: &[&str]) -> (Output, Value) {
    let out = Command::new(BIN)
        .args(["--config", CONFIG, "sort", "--sim", "--headless", "--json"])
        .args(extra)
        .output()
        .unwrap();
    let report = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON report ({e}): {}\n{}", stdout(&out), stderr(&out)));
    (out, report)
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn the_original_motion_is_timed_per_pick_cycle_and_per_cube_and_every_attempt_is_charged() {
    let (out, planned) = sort(&["--seed", "7", "--cubes", "2"]);
    assert_eq!(out.status.code(), Some(0), "{planned}");
    let (out, original) = sort(&["--seed", "7", "--cubes", "2", "--motion", "original"]);
    assert_eq!(out.status.code(), Some(0), "{original}");
    for r in [&planned, &original] {
        let attempts = f(r, "grasp_attempts");
        let sorted = f(r, "cubes_sorted_correctly");
        assert!(attempts > 0.0 && sorted > 0.0, "{r}");
        let per_cycle = f(r, "time_per_pick_cycle_s");
        let per_cube = f(r, "time_per_cube_sorted_s");
        assert!(
            (per_cycle - f(r, "sim_time_s") / attempts).abs() < 1e-6,
            "{r}"
        );
        assert!((per_cube - f(r, "sim_time_s") / sorted).abs() < 1e-6, "{r}");
        // Each closing of the jaws is charged to one true cube, closings on empty air too.
        let cubes = r["cubes"].as_array().unwrap();
        let charged: u64 = cubes.iter().map(|c| c["attempts"].as_u64().unwrap()).sum();
        assert_eq!(charged as f64, attempts, "{r}");
        for c in cubes.iter().filter(|c| c["result"] != "sorted") {
            assert!(c["attempts"].as_u64() > Some(0), "tried, so not 0: {r}");
            let why = c["reason"].as_str().unwrap_or_default();
            assert!(!why.is_empty(), "a cube left on the board says why: {r}");
        }
    }
    // The original retries its round (up to sort.max_attempts): more closings than cubes.
    assert!(f(&original, "grasp_attempts") > 2.0, "{original}");
    let ratio = |key: &str| f(&original, key) / f(&planned, key);
    let (per_cycle, per_cube) = (
        ratio("time_per_pick_cycle_s"),
        ratio("time_per_cube_sorted_s"),
    );
    eprintln!("original / planned: {per_cycle:.2}x per pick cycle, {per_cube:.2}x per cube sorted");
    assert!(per_cycle > 1.0, "{per_cycle}");
    assert!(
        per_cube > per_cycle,
        "failed grasps repeat: per cube {per_cube:.2}x, per cycle {per_cycle:.2}x"
    );
}

#[test]
fn a_full_disk_stops_the_recording_and_the_report_still_prints() {
    // A file-size limit stands in for a full disk: writes past it fail (SIGXFSZ ignored, so
    // the write returns an error instead of killing the process), as ENOSPC does.
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("session");
    let script = format!(
        "ulimit -f 512; trap '' XFSZ; exec \"{BIN}\" --config \"{CONFIG}\" sort --sim --headless \
         --json --seed 3 --cubes 1 --record \"{}\"",
        rec.display()
    );
    let out = Command::new("bash").args(["-c", &script]).output().unwrap();
    assert_eq!(out.status.code(), Some(5), "{}", stderr(&out));
    let r: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no report ({e}): {}\n{}", stdout(&out), stderr(&out)));
    // The run went on without the recording.
    assert_eq!(r["cubes_sorted_correctly"], 1, "{r}");
    let why = r["recording_error"].as_str().unwrap_or_default();
    let dir_text = rec.display().to_string();
    assert!(why.contains(&dir_text), "the file is named: {r}");
    let err = stderr(&out);
    assert!(
        err.contains("recording stopped") && err.contains(&dir_text),
        "{err}"
    );
}

#[test]
fn the_help_says_that_the_original_motion_retries() {
    let out = Command::new(BIN).args(["sort", "--help"]).output().unwrap();
    let help = stdout(&out);
    let motion = help
        .split("--motion")
        .nth(1)
        .and_then(|s| s.split("\n      --").next())
        .unwrap_or_default();
    assert!(motion.contains("original"), "{help}");
    assert!(motion.contains("repeats the round"), "{motion}");
    assert!(!motion.contains("no retry"), "{motion}");
}
