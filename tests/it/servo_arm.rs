//! `visarm arm` against the simulated device over a pty: JSON contracts, the gate (exit 4,
//! nothing sent), each fault (exit 5 saying which), scripted scenarios.

use crate::support::*;

fn json(o: &std::process::Output) -> serde_json::Value {
    serde_json::from_str(stdout(o).trim())
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

#[test]
fn get_json_contract_and_nothing_moves_on_connect() {
    let dev = Device::spawn(0.05, &[]);
    let o = dev.arm(&["get", "--json"]);
    dev.assert_success(&o);
    let v = json(&o);
    let servo = v["servo_deg"].as_array().unwrap();
    assert_eq!(servo.len(), 6);
    assert!(servo.iter().all(|a| a.as_f64() == Some(0.0)));
    assert_eq!(v["joints_deg"].as_array().unwrap().len(), 5);
    assert_eq!(v["gripper_deg"].as_f64(), Some(0.0));
    // Only a GET reached the firmware.
    dev.assert_received(&["GET", "HELLO"]);
}

#[test]
fn set_json_contract_sends_through_the_gate_and_waits() {
    let dev = Device::spawn(0.05, &[]);
    let o = dev.arm(&[
        "set",
        "--joints",
        "40,-20,10,5,-10",
        "--gripper",
        "closed",
        "--json",
    ]);
    dev.assert_success(&o);
    let v = json(&o);
    assert_eq!(v["completed"], serde_json::Value::Bool(true));
    let sent: Vec<String> = v["sent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    // 40 degrees at no more than 25 per SET: at least two segments, ending on the target.
    assert!(sent.len() >= 2, "{sent:?}");
    assert_eq!(sent.last().unwrap(), "SET 40 -20 10 5 -10 35");
    // Every SET reached the device, in order, each followed by its GET read-back.
    let mut expected = vec!["GET".to_string(), "HELLO".to_string()];
    for s in &sent {
        expected.push(s.clone());
        expected.push("GET".to_string());
    }
    let expected: Vec<&str> = expected.iter().map(String::as_str).collect();
    dev.assert_received(&expected);
    // Each step within the configured max step.
    let mut prev = [0i32; 6];
    for s in &sent {
        let a: Vec<i32> = s[4..].split(' ').map(|x| x.parse().unwrap()).collect();
        for i in 0..6 {
            assert!((a[i] - prev[i]).abs() <= 25, "{s}");
            prev[i] = a[i];
        }
    }
}

#[test]
fn set_text_output_shows_the_stop_latency() {
    let dev = Device::spawn(0.05, &[]);
    let o = dev.arm(&["set", "--joints", "10,0,0,0"]);
    dev.assert_success(&o);
    let out = stdout(&o);
    assert!(out.contains("sent: SET 10 0 0 0 -10 0"), "{out}");
    assert!(out.contains("a stop takes effect within"), "{out}");
}

#[test]
fn gate_refusal_exits_4_and_nothing_reaches_the_device() {
    let dev = Device::spawn(0.05, &[]);
    for (joints, gripper, needle) in [
        ("95,0,0,0,0", None, "base"),
        ("0,-85,0,0,0", None, "shoulder"),
        ("0,0,0,0,0", Some("40"), "gripper"),
    ] {
        let mut args = vec!["set", "--joints", joints];
        if let Some(g) = gripper {
            args.extend(["--gripper", g]);
        }
        let o = dev.arm(&args);
        assert_eq!(o.status.code(), Some(4), "{joints}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains("refused") && err.contains(needle) && err.contains("limits"),
            "{err}"
        );
    }
    // Bad numbers are bad input (exit 2), also without sending.
    let o = dev.arm(&["set", "--joints", "nan,0,0,0,0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = dev.arm(&["set", "--joints", "0,0,0,0,0", "--gripper", "half"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // A good command afterwards proves the device was listening all along.
    let o = dev.arm(&["get", "--json"]);
    dev.assert_success(&o);
    // Only the last command's GET reached the device.
    dev.assert_received(&["GET", "HELLO"]);
    let opens = dev
        .log()
        .iter()
        .filter(|l| l.contains("port opened"))
        .count();
    assert_eq!(
        opens,
        1,
        "refused commands never even opened the port: {:#?}",
        dev.log()
    );
}

fn assert_fault(o: &std::process::Output, words: &[&str]) {
    assert_eq!(
        o.status.code(),
        Some(5),
        "stdout {} stderr {}",
        stdout(o),
        stderr(o)
    );
    let err = stderr(o);
    assert!(
        words.iter().any(|w| err.contains(w)),
        "expected one of {words:?} in {err}"
    );
    let out = stdout(o);
    if out.is_empty() {
        return;
    }
    // With --json a fault prints its own object: what was sent, and that the pose is unknown.
    let v: serde_json::Value = serde_json::from_str(&out)
        .unwrap_or_else(|e| panic!("a fault prints no success output, only JSON ({e}): {out}"));
    assert_eq!(v["completed"], false, "{out}");
    assert_eq!(v["pose_known"], false, "{out}");
    assert!(v["sent"].is_array(), "{out}");
    let kind = v["error"]["kind"].as_str().unwrap_or_default();
    assert!(
        ["timed_out", "controller_reset", "device_error", "io"].contains(&kind),
        "{out}"
    );
    let message = v["error"]["message"].as_str().unwrap_or_default();
    assert!(words.iter().any(|w| message.contains(w)), "{out}");
}

#[test]
fn silent_device_is_a_time_out() {
    let dev = Device::spawn(0.05, &["--faults", "silent"]);
    let o = dev.arm(&["get", "--json"]);
    assert_fault(&o, &["timed out", "time-out"]);
    // Nothing came back at all: power and port are what to check.
    assert!(stderr(&o).contains("port is right"), "{}", stderr(&o));
}

#[test]
fn reset_during_set_is_reported_as_a_reset() {
    let dev = Device::spawn(0.05, &["--faults", "reset-during-set"]);
    let o = dev.arm(&["set", "--joints", "20,0,0,0,0", "--json"]);
    assert_fault(&o, &["reset"]);
    // The driver sent nothing after the read-back that revealed the reset.
    dev.assert_received(&["GET", "HELLO", "SET 20 0 0 0 0 0", "GET"]);
    assert!(dev.log().iter().any(|l| l.contains("brownout")));
}

#[test]
fn drop_ready_is_a_time_out_never_a_success() {
    let dev = Device::spawn(0.05, &["--faults", "drop-ready"]);
    let o = dev.arm(&["set", "--joints", "20,0,0,0,0", "--json"]);
    assert_fault(&o, &["timed out", "time-out"]);
    dev.assert_received(&["GET", "HELLO", "SET 20 0 0 0 0 0"]);
}

#[test]
fn garbled_replies_are_a_device_error() {
    let dev = Device::spawn(0.05, &["--faults", "garble"]);
    let o = dev.arm(&["get"]);
    assert_fault(&o, &["garbled"]);
}

#[test]
fn stalled_motion_times_out() {
    // 26 steps (1274 ms) modelled; stalled ten times slower it overruns the deadline.
    let dev = Device::spawn(0.2, &["--faults", "stall"]);
    let o = dev.arm(&["set", "--joints", "20,0,0,0,0"]);
    assert_fault(&o, &["timed out", "time-out"]);
    // The device echoed: the hint is about a board that went quiet, not about power or port.
    assert!(stderr(&o).contains("went quiet"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("port is right"), "{}", stderr(&o));
}

#[test]
fn scripted_reset_on_the_second_set() {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenarios/reset-on-second-set.toml"
    );
    let dev = Device::spawn(0.05, &["--script", script]);
    let o = dev.arm(&["set", "--joints", "40,0,0,0,0", "--json"]);
    assert_fault(&o, &["reset"]);
    // The first SET completed, the second reset (and its read-back showed it).
    dev.assert_received(&[
        "GET",
        "HELLO",
        "SET 20 0 0 0 0 0",
        "GET",
        "SET 40 0 0 0 0 0",
        "GET",
    ]);
    assert!(
        dev.log()
            .iter()
            .any(|l| l.contains("fault reset-during-set armed"))
    );
}

#[test]
fn bad_device_arguments_are_bad_input() {
    for args in [
        vec!["sim", "device", "--pty", "--faults", "smoke"],
        vec!["sim", "device", "--pty", "--time-scale", "-1"],
        vec!["sim", "device", "--pty", "--script", "/nonexistent.toml"],
        vec!["sim", "device"],
    ] {
        let o = std::process::Command::new(BIN)
            .args(["--config", CONFIG])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stdout(&o).is_empty());
    }
}

#[test]
fn unopenable_port_is_a_device_fault() {
    let o = std::process::Command::new(BIN)
        .args([
            "--config",
            CONFIG,
            "arm",
            "--port",
            "/dev/nonexistent-visarm",
            "get",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(5));
    assert!(stderr(&o).contains("/dev/nonexistent-visarm"));
}

#[test]
fn a_reset_on_a_long_segment_is_reported_as_a_reset() {
    // A 1.5 s first segment: the reset's banner comes before 0.9 of the motion could be over
    // (or, if the host is slow to read it, the read-back shows the zeroed angles).
    let dev = Device::spawn(0.05, &["--faults", "reset-during-set"]);
    let o = dev.arm(&["set", "--joints", "25,25,0,0,0", "--gripper", "0"]);
    assert_fault(&o, &["reset"]);
    // `visarm arm` has exited: once the device saw each of its opens closed again, it has read
    // every line that was sent.
    dev.wait_log("the port closed after the run", |l| {
        let opened = l.iter().filter(|s| s.contains("port opened")).count();
        let closed = l
            .iter()
            .filter(|s| *s == "event: port closed by the host")
            .count();
        opened > 0 && closed >= opened
    });
    let sets = dev
        .received()
        .into_iter()
        .filter(|l| l.starts_with("SET"))
        .count();
    assert_eq!(sets, 1, "nothing after the reset: {:?}", dev.received());
}
