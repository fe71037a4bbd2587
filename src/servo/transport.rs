//! The byte link to a firmware. The driver takes all its time from here, so an in-process
//! simulated link runs on a simulated clock (instantly) and the serial one on the wall clock.

use std::fmt;

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TransportError {
    /// The port could not be opened, read or written.
    Io(String),
}

impl fmt::Display for TransportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TransportError::Io(m) => write!(f, "serial I/O error: {m}"),
        }
    }
}

impl std::error::Error for TransportError {}

pub trait Transport: Send {
    /// Writes all of `bytes` now.
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError>;

    /// Returns the bytes that arrive before `deadline_ms` (this transport's clock) as soon as
    /// there are some; an empty vector once the deadline has passed with nothing.
    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError>;

    /// This transport's clock, ms.
    fn now_ms(&mut self) -> u64;

    /// Closes and opens the link again (on the Uno this resets the board).
    fn reopen(&mut self) -> Result<(), TransportError>;

    /// A name for messages (the port path).
    fn name(&self) -> String;
}
