//! The one helper module of the integration tests: the binary and the shipped config, a
//! patience for waits, the simulated device on a pty ([`pty`]), simulated scenes ([`scene`])
//! and fixtures made once per build ([`once`]).
#![allow(dead_code)]

mod once;
mod pty;
mod scene;

pub use once::*;
pub use pty::*;
pub use scene::*;

use std::process::Output;
use std::time::Duration;

pub const BIN: &str = env!("CARGO_BIN_EXE_visarm");
pub const CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/visarm.toml");

/// Generous: the machine may be loaded. Never a performance threshold.
/// A simulated arm's assembly bias that the calibration tests recover: the joints and
/// their true offsets, deg, and the same as a `--sim-bias` value.
pub const CALIBRATION_BIAS: [(&str, f64); 4] = [
    ("base", 4.0),
    ("shoulder", -3.0),
    ("elbow", 2.5),
    ("wrist_pitch", -5.0),
];
pub const CALIBRATION_BIAS_ARG: &str = "base=4,shoulder=-3,elbow=2.5,wrist_pitch=-5";

pub const PATIENCE: Duration = Duration::from_secs(30);

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The shipped config.
pub fn config() -> visarm::config::Config {
    visarm::config::Config::load(std::path::Path::new(CONFIG)).expect("the shipped config loads")
}
