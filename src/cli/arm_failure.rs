//! Why a one-shot `visarm arm` command failed, as its exit code, its line on stderr and, with
//! `--json`, its answer on stdout: `{"completed":false,"sent":[..],"error":{"kind","message"},
//! "pose_known":b}`: what was already sent, and whether the arm's pose is still what it was.

use super::answer;
use crate::exit::{CommandError, ExitCode};
use crate::servo::{BusError, Refusal};

#[derive(Debug, thiserror::Error)]
pub(super) enum ArmFailure {
    /// Bad input, or the config cannot describe the link (nothing opened).
    #[error("{0}")]
    Input(CommandError),
    /// The safety gate refused (exit 4): nothing of this command was sent.
    #[error("{0}")]
    Refused(#[from] Refusal),
    /// The port, the device or the bus failed (exit 5): at connect or during the move.
    #[error("{0}")]
    Bus(#[from] BusError),
}

impl ArmFailure {
    fn code(&self) -> ExitCode {
        match self {
            ArmFailure::Input(e) => e.code,
            ArmFailure::Refused(_) => ExitCode::Refused,
            ArmFailure::Bus(_) => ExitCode::Fault,
        }
    }

    /// A short stable name for scripts: the bus error's kind, `refused`, or the exit code's.
    fn kind(&self) -> &'static str {
        match self {
            ArmFailure::Input(e) => answer::kind(e.code),
            ArmFailure::Refused(_) => "refused",
            ArmFailure::Bus(e) => e.kind(),
        }
    }

    /// Whether the arm's pose is still what it was before the command. A refusal sent nothing
    /// (unless it was refused because the pose is unknown); a bus error says for itself.
    pub(super) fn pose_known(&self) -> bool {
        match self {
            ArmFailure::Input(_) => true,
            ArmFailure::Refused(r) => *r != Refusal::PoseUnknown,
            ArmFailure::Bus(e) => e.pose_known(),
        }
    }

    fn message(&self) -> String {
        match self {
            ArmFailure::Bus(e) if !e.pose_known() => {
                format!("{e} (the arm's pose is now unknown)")
            }
            other => other.to_string(),
        }
    }

    /// The `--json` answer, with the `SET`s sent before the failure.
    pub(super) fn answer(&self, sent: &[String]) -> serde_json::Value {
        serde_json::json!({
            "completed": false,
            "sent": sent,
            "error": answer::error_value(self.kind(), &self.message()),
            "pose_known": self.pose_known(),
        })
    }

    /// The error for stderr and the exit code, keeping the cause.
    pub(super) fn into_command_error(self, sent: &[String]) -> CommandError {
        let mut message = self.message();
        if !sent.is_empty() {
            message.push_str(&format!("; sent before it: {}", sent.join(", ")));
        }
        let code = self.code();
        match self {
            ArmFailure::Input(e) => CommandError { message, ..e },
            ArmFailure::Refused(r) => CommandError::new(code, message).with_source(r),
            ArmFailure::Bus(e) => CommandError::new(code, message).with_source(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_keeps_the_pose_unless_it_is_the_unknown_pose() {
        let r = Refusal::NoIntegerServoAngle {
            joint: crate::joint::Joint::Base,
        };
        let a = ArmFailure::from(r).answer(&[]);
        assert_eq!(a["pose_known"], true);
        assert_eq!(a["error"]["kind"], "refused");
        assert_eq!(a["completed"], false);
        let a = ArmFailure::from(Refusal::PoseUnknown).answer(&[]);
        assert_eq!(a["pose_known"], false);
        let e = ArmFailure::from(Refusal::PoseUnknown).into_command_error(&[]);
        assert_eq!(e.code, ExitCode::Refused);
        assert!(std::error::Error::source(&e).is_some());
    }

    #[test]
    fn a_bus_error_names_its_kind_and_what_was_sent() {
        let e = BusError::TimedOut {
            waiting_for: "the echo of GET",
            after_ms: 500,
        };
        let f = ArmFailure::from(e);
        let sent = vec!["SET 1 0 0 0 0 0".to_string()];
        let a = f.answer(&sent);
        assert_eq!(a["error"]["kind"], "timed_out");
        assert_eq!(a["pose_known"], false);
        assert_eq!(a["sent"][0], "SET 1 0 0 0 0 0");
        let e = f.into_command_error(&sent);
        assert_eq!(e.code, ExitCode::Fault);
        assert!(e.message.contains("sent before it: SET 1"), "{e}");
        assert!(e.message.contains("pose is now unknown"), "{e}");
    }
}
