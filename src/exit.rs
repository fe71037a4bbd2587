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
    /// What was looked for is not in the frame (`visarm register`: the board).
    NotFound = 6,
}

/// An error on its way out of a command: a message for stderr, the exit code, and the typed
/// error it came from when there is one (for `source()`).
#[derive(Debug)]
pub struct CommandError {
    pub code: ExitCode,
    pub message: String,
    pub source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

impl CommandError {
    pub fn new(code: ExitCode, message: impl Into<String>) -> Self {
        CommandError {
            code,
            message: message.into(),
            source: None,
        }
    }

    /// Keeps the error this one came from.
    pub fn with_source(mut self, source: impl std::error::Error + Send + Sync + 'static) -> Self {
        self.source = Some(Box::new(source));
        self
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

impl std::error::Error for CommandError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|e| e as &(dyn std::error::Error + 'static))
    }
}

impl From<crate::config::ConfigError> for CommandError {
    fn from(e: crate::config::ConfigError) -> Self {
        CommandError::bad_input(e.to_string()).with_source(e)
    }
}
