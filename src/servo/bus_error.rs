//! What can go wrong on the servo bus, as typed values: why a request failed, why the bus is
//! halted, and whether the arm's pose is still known afterwards.

use super::codec::{CHANNELS, ServoDeg};
use super::transport::TransportError;

/// Why the firmware most likely reset. Nothing on the wire says so for certain: the boot banner
/// and the end of a `SET` are the same word, `READY`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResetEvidence {
    /// `READY` sooner than the motion allows: most likely the boot banner.
    #[error(
        "READY came {after_ms} ms after '{line}', but the move takes {motion_ms} ms: most likely the boot banner of a controller that reset"
    )]
    EarlyReady {
        line: String,
        after_ms: u64,
        motion_ms: u64,
    },
    /// `READY` where none belongs.
    #[error(
        "READY while waiting for {waiting_for}: most likely the controller rebooted and printed its banner"
    )]
    ReadyOutOfPlace { waiting_for: &'static str },
    /// `READY` from a bus nobody had sent anything to.
    #[error("READY while the bus was idle: most likely the controller reset (a brown-out?)")]
    ReadyWhileIdle,
    /// After a `SET` every angle reads 0, which is where the firmware boots.
    #[error(
        "after '{line}' the angles read back {} (all 0, where the firmware boots): most likely the board rebooted mid-move",
        fmt_angles(angles)
    )]
    AnglesZeroed {
        line: String,
        angles: [f64; CHANNELS],
    },
}

/// The firmware answered, but not as it should have.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeviceFault {
    /// `ERR ...` or a `COUNT` other than 6.
    #[error("device error: {0}")]
    Refused(String),
    #[error("garbled reply from the device: {0:?}")]
    Garbled(String),
    #[error("unexpected reply from the device: {0}")]
    Unexpected(String),
    /// The `GET` after a `SET` shows other angles than the `SET`'s.
    #[error(
        "read-back mismatch after '{line}': the firmware reports {}",
        fmt_angles(angles)
    )]
    ReadBackMismatch {
        line: String,
        angles: [f64; CHANNELS],
    },
    /// Our firmware's dead-man halted a move: the host fell silent for too long.
    #[error(
        "the firmware's dead-man halted the move at {} (no line reached it in time)",
        fmt_angles(angles)
    )]
    DeadMan { angles: [f64; CHANNELS] },
    /// The device would not go quiet long enough to resume.
    #[error("the device keeps sending: cannot resume (reconnect, or check the cable)")]
    KeepsSending,
}

/// Why nothing is sent.
#[derive(Debug, Clone, thiserror::Error)]
pub enum HaltReason {
    #[error("not connected yet")]
    NotConnected,
    #[error("reconnecting")]
    Reconnecting,
    /// A fault halted it; the pose is unknown until the bus is resumed.
    #[error("{0}")]
    Fault(Box<BusError>),
}

#[derive(Debug, Clone, thiserror::Error)]
pub enum BusError {
    /// No complete reply before the deadline. Never a success.
    #[error(
        "timed out after {after_ms} ms waiting for {waiting_for}{}",
        timeout_hint(waiting_for)
    )]
    TimedOut {
        waiting_for: &'static str,
        after_ms: u64,
    },
    /// The controller most likely reset: the pose is unknown.
    #[error(
        "controller reset: {0}; the pose is unknown and nothing more is sent until the bus is resumed"
    )]
    Reset(ResetEvidence),
    /// The firmware refused a request or answered something wrong.
    #[error("{0}")]
    Device(DeviceFault),
    /// A halted bus refuses to send.
    #[error("the servo bus is halted ({0}): resume it first")]
    Halted(HaltReason),
    /// The plan was made for another pose than the current one.
    #[error("the plan starts from {plan_from:?} but the arm is at {pose:?}: plan again")]
    StalePlan { plan_from: ServoDeg, pose: ServoDeg },
    /// A request longer than the firmware's receive buffer.
    #[error(
        "a {bytes}-byte request does not fit the firmware's {buffer_bytes}-byte receive buffer"
    )]
    TooLong { bytes: usize, buffer_bytes: usize },
    /// The link itself failed (a device unplugged: `BrokenPipe`); the cause is kept.
    #[error("{0}")]
    Io(#[from] TransportError),
}

impl BusError {
    /// Whether the arm's pose is still what the bus last knew. False after anything whose
    /// outcome on the arm is unknown (time-out, reset, a device that went, a wrong reply).
    pub fn pose_known(&self) -> bool {
        matches!(self, BusError::StalePlan { .. } | BusError::TooLong { .. })
    }

    /// Whether this error halts the bus (everything but the refusals made before sending).
    pub fn halts(&self) -> bool {
        !matches!(
            self,
            BusError::Halted(_) | BusError::StalePlan { .. } | BusError::TooLong { .. }
        )
    }

    /// A short stable name for scripts (`visarm arm --json`) and logs.
    pub fn kind(&self) -> &'static str {
        match self {
            BusError::TimedOut { .. } => "timed_out",
            BusError::Reset(_) => "controller_reset",
            BusError::Device(_) => "device_error",
            BusError::Halted(_) => "halted",
            BusError::StalePlan { .. } => "stale_plan",
            BusError::TooLong { .. } => "too_long",
            BusError::Io(_) => "io",
        }
    }
}

/// What to check when a request timed out: nothing at all came back, or the device answered
/// and then went quiet mid-request.
fn timeout_hint(waiting_for: &str) -> &'static str {
    if waiting_for.starts_with("the echo") {
        ": nothing came back; check that the arm is powered and the port is right"
    } else {
        ": the device answered, then went quiet; a stalled servo may have browned the board out"
    }
}

pub(crate) fn fmt_angles(a: &[f64; CHANNELS]) -> String {
    let parts: Vec<String> = a.iter().map(|v| format!("{v:.1}")).collect();
    parts.join(" ")
}
