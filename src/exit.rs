//! Process exit codes shared by every command, and the error that carries one.

use std::fmt;

/// The contract every command keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitCode {
    Ok = 0,
    /// Bad input on the command line or in the config.
    BadInput = 2,
    /// The target cannot be reached by any candidate.
    Unreachable = 3,
    /// The safety gate refused the command; nothing was sent.
    Refused = 4,
    /// The device or the run failed (time-out, reset, I/O).
    Fault = 5,
}

/// An error on its way out of a command: a message for stderr and the exit code.
#[derive(Debug)]
pub struct CommandError {
    pub code: ExitCode,
    pub message: String,
}

impl CommandError {
    pub fn new(code: ExitCode, message: impl Into<String>) -> Self {
        CommandError {
            code,
            message: message.into(),
        }
    }

    pub fn bad_input(message: impl Into<String>) -> Self {
        CommandError::new(ExitCode::BadInput, message)
    }
}

impl fmt::Display for CommandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CommandError {}

impl From<crate::config::ConfigError> for CommandError {
    fn from(e: crate::config::ConfigError) -> Self {
        CommandError::bad_input(e.to_string())
    }
}
