//! Every `--json` command answers on stdout when it fails, with the exit code a script checks:
//! `arm` refused by the gate (exit 4) or against a device that fails at connect (exit 5),
//! `sort` on a simulated or a real (pty) firmware that never answers, and any other failure
//! as `{"error":{"kind","message"},"exit_code"}`.

use crate::support::{BIN, CONFIG, Device, stderr, stdout};
use serde_json::Value;
use std::process::{Command, Output};

fn json(o: &Output) -> Value {
    serde_json::from_str(stdout(o).trim()).unwrap_or_else(|e| {
        panic!(
            "stdout is not one JSON answer ({e}): {:?}\nstderr: {}",
            stdout(o),
            stderr(o)
        )
    })
}

/// The failure answer of `visarm arm`.
fn assert_arm_answer(o: &Output, code: i32, kind: &str, pose_known: bool) -> Value {
    assert_eq!(o.status.code(), Some(code), "{}", stderr(o));
    let v = json(o);
    assert_eq!(v["completed"], false, "{v}");
    assert!(v["sent"].is_array(), "{v}");
    assert_eq!(v["error"]["kind"], kind, "{v}");
    assert!(
        !v["error"]["message"]
            .as_str()
            .unwrap_or_default()
            .is_empty()
    );
    assert_eq!(v["pose_known"], pose_known, "{v}");
    v
}

#[test]
fn a_refused_set_answers_with_nothing_sent_and_the_pose_kept() {
    let dev = Device::spawn(0.05, &[]);
    let o = dev.arm(&["set", "--joints", "95,0,0,0,0", "--json"]);
    let v = assert_arm_answer(&o, 4, "refused", true);
    assert_eq!(v["sent"].as_array().unwrap().len(), 0, "{v}");
    assert!(
        v["error"]["message"].as_str().unwrap().contains("base"),
        "{v}"
    );
    // The gate refused before the port was opened: the device heard nothing. A good command
    // afterwards is the proof: once its port closed again the device has read every line sent
    // before, and only its own GET is there.
    let o = dev.arm(&["get", "--json"]);
    dev.assert_success(&o);
    dev.wait_log("the port closed after the get", |l| {
        l.iter()
            .skip_while(|s| *s != "rx: GET")
            .any(|s| s == "event: port closed by the host")
    });
    assert_eq!(dev.received(), ["GET", "HELLO"], "{:?}", dev.log());
}

#[test]
fn a_silent_device_answers_get_and_set_with_a_time_out() {
    let dev = Device::spawn(0.05, &["--faults", "silent"]);
    for args in [
        vec!["get", "--json"],
        vec!["set", "--joints", "10,0,0,0,0", "--json"],
    ] {
        let o = dev.arm(&args);
        let v = assert_arm_answer(&o, 5, "timed_out", false);
        assert_eq!(v["sent"].as_array().unwrap().len(), 0, "{args:?}: {v}");
    }
}

#[test]
fn a_garbling_device_answers_with_a_device_error() {
    let dev = Device::spawn(0.05, &["--faults", "garble"]);
    let o = dev.arm(&["get", "--json"]);
    assert_arm_answer(&o, 5, "device_error", false);
}

#[test]
fn a_port_that_cannot_be_opened_answers_with_an_io_error() {
    let o = Command::new(BIN)
        .args([
            "--config",
            CONFIG,
            "arm",
            "--port",
            "/dev/nonexistent-visarm",
        ])
        .args(["set", "--joints", "10,0,0,0,0", "--json"])
        .output()
        .unwrap();
    let v = assert_arm_answer(&o, 5, "io", false);
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("/dev/nonexistent-visarm"),
        "{v}"
    );
}

#[test]
fn a_simulated_firmware_that_never_answers_still_gets_a_sort_report() {
    for fault in ["silent", "garble"] {
        let o = Command::new(BIN)
            .args(["--config", CONFIG, "sort", "--sim", "--headless", "--json"])
            .args(["--seed", "3", "--cubes", "2", "--sim-faults", fault])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(5), "{fault}: {}", stderr(&o));
        let r = json(&o);
        assert_eq!(r["cubes_total"], 2, "{fault}: {r}");
        assert_eq!(r["cubes_left"], 2, "{fault}: {r}");
        assert_eq!(r["grasp_attempts"], 0, "{fault}: {r}");
        let faults = r["faults"].as_array().unwrap();
        assert!(
            faults[0].as_str().unwrap().starts_with("connect: "),
            "{fault}: {r}"
        );
        for c in r["cubes"].as_array().unwrap() {
            assert!(c["reason"].as_str().is_some(), "{fault}: {r}");
        }
        assert!(stderr(&o).contains("connect"), "{}", stderr(&o));
    }
}

#[test]
fn a_real_rig_that_never_answers_still_gets_a_sort_report() {
    let frames = crate::support::survey_frame_dir(7, 2);
    let dev = Device::spawn(0.05, &["--faults", "silent"]);
    let o = Command::new(BIN)
        .args(["--config", CONFIG, "sort", "--headless", "--json"])
        .args(["--port", &dev.path, "--time-scale", "0.05"])
        .arg("--camera")
        .arg(frames.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    let r = json(&o);
    assert_eq!(r["port"], dev.path.as_str(), "{r}");
    assert_eq!(r["cubes_seen"], 0, "{r}");
    let fault = r["faults"][0].as_str().unwrap_or_default();
    assert!(
        fault.starts_with("connect: ") && fault.contains("timed out"),
        "{r}"
    );
    // Nothing but the connect's GET reached the device.
    assert!(
        dev.received().iter().all(|l| l == "GET"),
        "{:?}",
        dev.received()
    );
}

/// Runs `args`, which must fail as bad input (exit 2), and its JSON answer saying so.
fn bad_input(args: &[&str]) -> (Output, Value) {
    let o = Command::new(BIN).args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["error"]["kind"], "bad_input", "{v}");
    assert_eq!(v["exit_code"], 2, "{v}");
    (o, v)
}

#[test]
fn any_other_failure_answers_with_its_kind_and_exit_code() {
    let missing = "/nonexistent/visarm.toml";
    let (_, v) = bad_input(&["--config", missing, "ik", "--target", "250,0,50", "--json"]);
    assert!(
        v["error"]["message"].as_str().unwrap().contains(missing),
        "{v}"
    );
    // Without --json the failure prints nothing on stdout.
    let o = Command::new(BIN)
        .args(["--config", missing, "ik", "--target", "250,0,50"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
}

#[test]
fn a_command_line_that_does_not_parse_answers_too() {
    let (o, v) = bad_input(&["--config", CONFIG, "fk", "--joints", "1,2", "--json"]);
    let message = v["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("--joints") && message.contains("got 2 numbers"),
        "{v}"
    );
    // The parser's own message stays on stderr.
    assert!(stderr(&o).contains("got 2 numbers"), "{}", stderr(&o));
    // Help is no failure: no answer on stdout but the help.
    let o = Command::new(BIN)
        .args(["fk", "--help", "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(!stdout(&o).contains("\"error\""), "{}", stdout(&o));
    // Without --json nothing on stdout.
    let o = Command::new(BIN)
        .args(["--config", CONFIG, "fk", "--joints", "1,2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
}
