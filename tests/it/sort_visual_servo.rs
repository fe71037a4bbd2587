//! The visual servo on a biased simulator, through the CLI: a 6 deg base bias (which the
//! planner does not know) spoils every first grasp; with `[sort] visual_servo = true` the
//! looks from the approach point move the targets onto the cubes, and more of them are held
//! first time and sorted. Biased shoulder and elbow put the jaws some 20 mm high along the
//! approach: the looks measure it from the cube's size and lower the target. The report lists
//! every look with its numbers.

use crate::support::{BIN, CONFIG};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn sort(config: &str) -> Value {
    sort_biased(config, "base=6")
}

fn sort_biased(config: &str, bias: &str) -> Value {
    let out = Command::new(BIN)
        .args(["--config", config, "sort", "--sim", "--headless", "--json"])
        .args(["--seed", "3", "--cubes", "3", "--sim-bias", bias])
        .output()
        .unwrap();
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("no JSON report ({e}): {out:?}"))
}

fn with_servo(dir: &Path) -> String {
    let text = std::fs::read_to_string(CONFIG).unwrap();
    let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
    doc["sort"]["visual_servo"] = toml_edit::value(true);
    let path = dir.join("visarm.toml");
    std::fs::write(&path, doc.to_string()).unwrap();
    path.to_str().unwrap().to_string()
}

fn n(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn the_visual_servo_holds_more_cubes_first_time_on_a_biased_arm() {
    let off = sort(CONFIG);
    assert!(off.get("visual_servo").is_none(), "{off}");
    let dir = tempfile::tempdir().unwrap();
    let on = sort(&with_servo(dir.path()));
    let (first_off, first_on) = (
        n(&off, "first_try_successes"),
        n(&on, "first_try_successes"),
    );
    let (sorted_off, sorted_on) = (
        n(&off, "cubes_sorted_correctly"),
        n(&on, "cubes_sorted_correctly"),
    );
    assert!(
        first_on > first_off && sorted_on > sorted_off,
        "first try {first_off} -> {first_on}, sorted {sorted_off} -> {sorted_on}\noff {off}\non {on}"
    );
    let servo = &on["visual_servo"];
    let (looks, grasps) = (n(servo, "looks"), n(servo, "grasps"));
    assert!(grasps >= 1 && looks >= grasps, "{servo}");
    let log = servo["log"].as_array().unwrap();
    assert_eq!(log.len() as u64, looks);
    assert!(
        log.iter()
            .any(|l| l["shift_mm"].is_array() && l["look"] == 1),
        "{servo}"
    );
}

#[test]
fn the_visual_servo_lowers_the_jaws_of_an_arm_that_stands_high() {
    let bias = "shoulder=-3,elbow=2";
    let off = sort_biased(CONFIG, bias);
    let dir = tempfile::tempdir().unwrap();
    let on = sort_biased(&with_servo(dir.path()), bias);
    let cubes = n(&on, "cubes_total");
    assert_eq!(n(&off, "first_try_successes"), 0, "{off}");
    assert!(
        n(&on, "first_try_successes") + 1 >= cubes && n(&on, "cubes_sorted_correctly") == cubes,
        "{on}"
    );
    // The looks measured the height: the run's first look finds the cube well below the
    // jaws (later first looks start from a target the fitted joint errors already lowered).
    let log = on["visual_servo"]["log"].as_array().unwrap();
    assert!(
        log.first()
            .is_some_and(|l| l["look"] == 1 && l["shift_mm"][2].as_f64().is_some_and(|z| z < -10.0)),
        "{log:?}"
    );
}
