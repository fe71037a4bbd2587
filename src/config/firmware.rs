//! `[firmware]`: which firmware the console expects on the Uno, and the rig constants of our own
//! firmware (firmware/visarm, docs/visarm-firmware.md) that the host plans with and the
//! simulated device enforces. The numbers are the same facts as `firmware/visarm/rig.h`; a test
//! keeps the two equal (the AVR build reports its own in `HELLO` and `LIMITS`). Absent (configs
//! written before our firmware): the shipped values, and the original protocol.

use super::check::{Checker, Problem};
use serde::{Deserialize, Serialize};

/// `[firmware] protocol`: what the driver says on connect.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// Only the original `SET`/`GET`, byte for byte as before (no `HELLO`).
    Original,
    /// `HELLO` on connect: our firmware answers it and gets timed `MOVE`s and `STOP`; the
    /// original answers `ERR UNKNOWN_CMD` and gets `SET`/`GET` as before.
    #[default]
    Detect,
}

/// `[sim] firmware`: which firmware the simulated Uno runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SimFirmware {
    /// The original sketch (docs/firmware.md).
    #[default]
    Original,
    /// Ours (docs/visarm-firmware.md).
    Visarm,
}

impl SimFirmware {
    pub fn name(self) -> &'static str {
        match self {
            SimFirmware::Original => "original",
            SimFirmware::Visarm => "visarm",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Firmware {
    pub protocol: Protocol,
    /// Fastest each channel may turn in a `MOVE` (channels 0..5), deg/s (rig.h MAX_SPEED_DPS).
    pub speed_deg_per_s: [u16; 6],
    /// Fastest each channel may speed up or slow down in a `MOVE`, deg/s² (rig.h MAX_ACCEL_DPS2).
    pub accel_deg_per_s2: [u16; 6],
    /// One servo frame: the interpolator writes the PWM this often, ms (rig.h FRAME_MS).
    pub frame_ms: u64,
    /// A `MOVE` halts when no line arrives for this long, ms (rig.h DEADMAN_MS).
    pub deadman_ms: u64,
    /// The host sends a keep-alive `GET` this often during a `MOVE`, ms (below deadman_ms).
    pub keepalive_ms: u64,
    /// Longest line the firmware keeps; the rest is dropped, bytes (rig.h LINE_BYTES).
    pub line_bytes: usize,
    /// Longest duration a `MOVE` may ask for, ms (rig.h MAX_MOVE_MS).
    pub max_move_ms: u64,
}

impl Default for Firmware {
    fn default() -> Self {
        Firmware {
            protocol: Protocol::Detect,
            speed_deg_per_s: [120, 90, 90, 150, 180, 180],
            accel_deg_per_s2: [360, 240, 240, 480, 600, 600],
            frame_ms: 20,
            deadman_ms: 300,
            keepalive_ms: 100,
            line_bytes: 96,
            max_move_ms: 60_000,
        }
    }
}

/// The fastest a servo may turn that any firmware limit can name, deg/s.
const MAX_SPEED_DEG_PER_S: u64 = 1000;
/// The largest acceleration limit, deg/s².
const MAX_ACCEL_DEG_PER_S2: u64 = 10_000;

pub fn problems(f: &Firmware) -> Vec<Problem> {
    let mut c = Checker::default();
    for (i, v) in f.speed_deg_per_s.iter().enumerate() {
        c.count(
            &format!("firmware.speed_deg_per_s[{i}]"),
            *v,
            1,
            MAX_SPEED_DEG_PER_S,
            "deg/s",
        );
    }
    for (i, v) in f.accel_deg_per_s2.iter().enumerate() {
        c.count(
            &format!("firmware.accel_deg_per_s2[{i}]"),
            *v,
            1,
            MAX_ACCEL_DEG_PER_S2,
            "deg/s^2",
        );
    }
    c.count("firmware.frame_ms", f.frame_ms, 1, 100, "ms");
    c.count(
        "firmware.deadman_ms",
        f.deadman_ms,
        f.frame_ms,
        10_000,
        "ms",
    );
    c.count(
        "firmware.keepalive_ms",
        f.keepalive_ms,
        1,
        f.deadman_ms.saturating_sub(1).max(1),
        "ms (below deadman_ms)",
    );
    c.count(
        "firmware.line_bytes",
        f.line_bytes as u64,
        16,
        1024,
        "bytes",
    );
    c.count(
        "firmware.max_move_ms",
        f.max_move_ms,
        f.frame_ms,
        600_000,
        "ms",
    );
    c.into_problems()
}
