//! The `fk` and `ik` commands' output contracts and exit codes.

use serde_json::Value;
use std::process::{Command, Output};

fn visarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_visarm"))
        .args(args)
        .output()
        .unwrap()
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stdout)))
}

#[test]
fn fk_json_gives_position_and_approach() {
    let out = visarm(&["fk", "--joints", "-6,29,77,90,-10", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v = json(&out);
    let p: Vec<f64> = serde_json::from_value(v["position_mm"].clone()).unwrap();
    let a: Vec<f64> = serde_json::from_value(v["approach"].clone()).unwrap();
    let want = [134.72, -14.16, 166.73];
    assert!(
        p.iter().zip(want).all(|(x, w)| (x - w).abs() < 0.01),
        "{p:?}"
    );
    assert!((a.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-9);
}

#[test]
fn fk_with_four_joints_uses_the_configured_wrist_roll() {
    let four = json(&visarm(&["fk", "--joints", "10,20,30,40", "--json"]));
    let five = json(&visarm(&["fk", "--joints", "10,20,30,40,-10", "--json"]));
    assert_eq!(four, five);
}

#[test]
fn ik_json_follows_the_contract() {
    let out = visarm(&["ik", "--target", "250,0,50", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v = json(&out);
    assert_eq!(v["target_mm"], serde_json::json!([250.0, 0.0, 50.0]));
    let candidates = v["candidates"].as_array().unwrap();
    let chosen = &candidates[v["chosen"].as_u64().unwrap() as usize];
    assert_eq!(chosen["rejected"], Value::Null);
    assert_eq!(chosen["within_limits"], Value::Bool(true));
    assert!(chosen["fk_error_mm"].as_f64().unwrap() < 0.5);
    assert_eq!(chosen["joints_deg"].as_array().unwrap().len(), 5);
    assert!(chosen["branch"].as_str().unwrap().contains("elbow"));
    for c in candidates {
        for key in [
            "joints_deg",
            "pitch_deg",
            "branch",
            "fk_error_mm",
            "within_limits",
            "rejected",
        ] {
            assert!(c.get(key).is_some(), "{key} missing in {c}");
        }
    }
    // The chosen joints really reach the target.
    let q: Vec<String> = chosen["joints_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.to_string())
        .collect();
    let fk = json(&visarm(&["fk", "--joints", &q.join(","), "--json"]));
    let p: Vec<f64> = serde_json::from_value(fk["position_mm"].clone()).unwrap();
    assert!(
        (p[0] - 250.0).abs() < 0.5 && p[1].abs() < 0.5 && (p[2] - 50.0).abs() < 0.5,
        "{p:?}"
    );
}

#[test]
fn ik_unreachable_exits_3_with_chosen_null() {
    let out = visarm(&["ik", "--target", "600,0,50", "--json"]);
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(json(&out)["chosen"], Value::Null);
    let text = visarm(&["ik", "--target", "600,0,50"]);
    assert_eq!(text.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&text.stdout).contains("unreachable"));
}

#[test]
fn ik_with_a_given_pitch_keeps_it() {
    let v = json(&visarm(&[
        "ik",
        "--target",
        "200,50,60",
        "--pitch",
        "80",
        "--json",
    ]));
    let chosen = &v["candidates"][v["chosen"].as_u64().unwrap() as usize];
    assert_eq!(chosen["pitch_deg"].as_f64(), Some(80.0));
}

#[test]
fn bad_input_exits_2_with_a_reason() {
    // Values are parsed by clap: the flag and the reason are named before anything runs.
    for (args, reason) in [
        (
            &["fk", "--joints", "1,2,3"][..],
            "'--joints <DEG,..>': expected 4 or 5 joint angles",
        ),
        (
            &["fk", "--joints", "1,2,x,4"],
            "'--joints <DEG,..>': 'x' is not a finite number",
        ),
        (
            &["ik", "--target", "1,2"],
            "'--target <X,Y,Z>': expected a point as x,y,z",
        ),
        (
            &["ik", "--target", "250,0,50", "--pitch", "NaN"],
            "'--pitch <DEG>': 'NaN' is not a finite number",
        ),
        (
            &["ik", "--target", "250,0,50", "--from", "1,2,3,4,5,6"],
            "'--from <DEG,..>': expected 4 or 5",
        ),
        (
            &[
                "--config",
                "tests/configs/broken/syntax.toml",
                "fk",
                "--joints",
                "0,0,0,0",
            ],
            "visarm: tests/configs/broken/syntax.toml:5:",
        ),
    ] {
        let out = visarm(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(reason), "{args:?}: {err}");
    }
}

/// Without a subcommand `visarm` opens the console, which needs a terminal: from a pipe it
/// says so and points to the subcommands, and prints nothing on stdout.
#[test]
fn no_subcommand_without_a_terminal_explains() {
    let out = visarm(&[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("the console needs a terminal") && err.contains("visarm --help"),
        "{err}"
    );
}

#[test]
fn help_says_that_no_subcommand_opens_the_console() {
    let out = visarm(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Usage: visarm") && text.contains("opens the interactive console"),
        "{text}"
    );
    assert!(
        text.contains("--time-scale") && text.contains("--port") && text.contains("--log-file"),
        "{text}"
    );
}

#[test]
fn ik_at_full_stretch_answers_instead_of_panicking() {
    // Issue 10: both used to exit 101 on `unreachable!` in the elbow branch choice.
    let swept = visarm(&["ik", "--target", "197.8,0,70.6", "--json"]);
    assert_eq!(swept.status.code(), Some(0), "{swept:?}");
    assert!(json(&swept)["chosen"].is_u64());
    let down = visarm(&["ik", "--target", "197.8,0,70.6", "--pitch", "90", "--json"]);
    assert_eq!(down.status.code(), Some(3), "{down:?}");
    assert_eq!(json(&down)["candidates"].as_array().map(Vec::len), Some(4));
}

#[test]
fn huge_numbers_are_printed_short_not_with_hundreds_of_digits() {
    let fk = visarm(&["fk", "--joints", "1e308,0,0,0,0"]);
    let text = String::from_utf8_lossy(&fk.stdout);
    assert!(text.contains("base 1e308 deg outside its limits"), "{text}");
    let ik = visarm(&["ik", "--target", "1e308,0,0"]);
    let text = String::from_utf8_lossy(&ik.stdout);
    assert!(text.contains("target (mm): x 1e308"), "{text}");
    for out in [&fk, &ik] {
        let longest = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::len)
            .max()
            .unwrap_or(0);
        assert!(longest < 200, "a line of {longest} characters");
    }
}
