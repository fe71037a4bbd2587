//! Our firmware's words (docs/visarm-firmware.md), with no I/O: who answered `HELLO`, the
//! `MOVE` line the gate builds, and the replies only our firmware prints. The original's words
//! stay in `codec`.

use super::codec::{CHANNELS, parse_angles};
use std::fmt;

/// Which firmware the driver talks to.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum FirmwareId {
    /// The original sketch (it answers `HELLO` with `ERR UNKNOWN_CMD`), or a driver told not
    /// to ask (`[firmware] protocol = "original"`).
    #[default]
    Original,
    /// Ours, with the version its `HELLO` gave.
    Visarm {
        version: String,
        /// `pca9685=ok`: the chip acknowledged its address.
        pca_ok: bool,
        /// Why it last started (`reset=`).
        reset: String,
    },
}

impl FirmwareId {
    pub fn is_visarm(&self) -> bool {
        matches!(self, FirmwareId::Visarm { .. })
    }
}

/// `original` or `visarm <version>`, as `arm get --json` and the console say it.
impl fmt::Display for FirmwareId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FirmwareId::Original => f.write_str("original"),
            FirmwareId::Visarm { version, .. } => write!(f, "visarm {version}"),
        }
    }
}

/// The line of a `HELLO` request, without its terminator.
pub const HELLO_LINE: &str = "HELLO";
/// The line of a `STOP` request, without its terminator.
pub const STOP_LINE: &str = "STOP";

/// One timed `MOVE` of all channels. Only the gate builds these (the constructor is private to
/// `servo`), so nothing it has not checked can be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MoveCommand {
    ms: u64,
    tenths: [i32; CHANNELS],
}

impl MoveCommand {
    pub(in crate::servo) fn new(ms: u64, tenths: [i32; CHANNELS]) -> Self {
        MoveCommand { ms, tenths }
    }

    /// The duration asked for, ms: the host's own plan at `[firmware]` limits (the firmware
    /// never moves faster, and may take longer by its own limits).
    pub fn ms(&self) -> u64 {
        self.ms
    }

    /// The targets, tenths of a degree.
    pub fn tenths(&self) -> [i32; CHANNELS] {
        self.tenths
    }

    /// The targets, deg.
    pub fn deg(&self) -> [f64; CHANNELS] {
        self.tenths.map(|t| f64::from(t) / 10.0)
    }

    /// The line without its terminator: `MOVE 720 40.0 -30.5 20.0 10.0 -10.0 35.0`.
    pub fn line(&self) -> String {
        let mut line = format!("MOVE {}", self.ms);
        for t in self.tenths {
            line.push(' ');
            line.push_str(&tenths_text(t));
        }
        line
    }
}

/// Tenths as our firmware writes them: `-12.5`, `0.0`.
pub fn tenths_text(t: i32) -> String {
    let sign = if t < 0 { "-" } else { "" };
    let a = t.unsigned_abs();
    format!("{sign}{}.{}", a / 10, a % 10)
}

/// A line only our firmware prints.
#[derive(Debug, Clone, PartialEq)]
pub enum VisarmReply {
    Hello(FirmwareId),
    /// `MOVING <T>`: the planned duration, ms.
    Moving(u64),
    /// `DONE a0 .. a5`: the move arrived.
    Done([f64; CHANNELS]),
    /// `STOPPED a0 .. a5`: halted by `STOP`.
    Stopped([f64; CHANNELS]),
    /// `DEADMAN a0 .. a5`: halted because no line came in time.
    Deadman([f64; CHANNELS]),
    ErrBusy,
    ErrRange,
}

/// Parses one of our firmware's own lines; `None` for anything else (the original's words
/// included).
pub fn parse_visarm_line(line: &str) -> Option<VisarmReply> {
    match line {
        "ERR BUSY" => return Some(VisarmReply::ErrBusy),
        "ERR RANGE" => return Some(VisarmReply::ErrRange),
        _ => {}
    }
    if let Some(rest) = line.strip_prefix("HELLO visarm ") {
        let mut words = rest.split(' ');
        let version = words.next().filter(|v| !v.is_empty())?.to_string();
        let mut pca_ok = false;
        let mut reset = String::from("unknown");
        for w in words {
            if let Some(v) = w.strip_prefix("pca9685=") {
                pca_ok = v == "ok";
            } else if let Some(v) = w.strip_prefix("reset=") {
                reset = v.to_string();
            }
        }
        return Some(VisarmReply::Hello(FirmwareId::Visarm {
            version,
            pca_ok,
            reset,
        }));
    }
    if let Some(ms) = line.strip_prefix("MOVING ") {
        return ms.parse().ok().map(VisarmReply::Moving);
    }
    let angles = |word: &str| line.strip_prefix(word).and_then(parse_angles);
    if let Some(a) = angles("DONE ") {
        return Some(VisarmReply::Done(a));
    }
    if let Some(a) = angles("STOPPED ") {
        return Some(VisarmReply::Stopped(a));
    }
    angles("DEADMAN ").map(VisarmReply::Deadman)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn move_lines_and_replies() {
        let m = MoveCommand::new(720, [400, -305, 200, 100, -100, 5]);
        assert_eq!(m.line(), "MOVE 720 40.0 -30.5 20.0 10.0 -10.0 0.5");
        assert_eq!(tenths_text(-5), "-0.5");
        assert_eq!(
            parse_visarm_line("MOVING 720"),
            Some(VisarmReply::Moving(720))
        );
        assert_eq!(
            parse_visarm_line("DONE 40.0 -30.5 20.0 10.0 -10.0 0.5"),
            Some(VisarmReply::Done([40.0, -30.5, 20.0, 10.0, -10.0, 0.5]))
        );
        assert_eq!(
            parse_visarm_line("STOPPED 1.0 0.0 0.0 0.0 0.0 0.0"),
            Some(VisarmReply::Stopped([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
        );
        let hello = "HELLO visarm 0.1.0 proto=1 pca9685=ok reset=external frame_ms=20 \
                     deadman_ms=300 caps=MOVE,STOP,LIMITS,TENTHS,DEADMAN";
        let Some(VisarmReply::Hello(id)) = parse_visarm_line(hello) else {
            panic!("{hello}")
        };
        assert_eq!(id.to_string(), "visarm 0.1.0");
        assert_eq!(
            id,
            FirmwareId::Visarm {
                version: "0.1.0".into(),
                pca_ok: true,
                reset: "external".into()
            }
        );
        for noise in [
            "ERR UNKNOWN_CMD",
            "DONE 1 2",
            "MOVING x",
            "HELLO visarm ",
            "READY",
        ] {
            assert_eq!(parse_visarm_line(noise), None, "{noise}");
        }
    }
}
