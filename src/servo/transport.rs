//! The byte link to a firmware. The driver takes all its time from here, so an in-process
//! simulated link runs on the simulator's clock and the serial one on the wall clock.

use std::sync::Arc;

/// What the link was doing when the operating system said no.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkOp {
    Open,
    Configure,
    Write,
    Read,
}

impl std::fmt::Display for LinkOp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LinkOp::Open => "open",
            LinkOp::Configure => "configure",
            LinkOp::Write => "write to",
            LinkOp::Read => "read from",
        })
    }
}

#[derive(Debug, Clone, thiserror::Error)]
pub enum TransportError {
    /// The port could not be opened, configured, read or written; the cause is kept.
    #[error("cannot {op} {port}: {source}")]
    Io {
        op: LinkOp,
        port: String,
        #[source]
        source: Arc<std::io::Error>,
    },
    /// The port was closed (a reopen failed half way).
    #[error("{port} is closed")]
    Closed { port: String },
}

impl TransportError {
    pub fn io(op: LinkOp, port: &str, source: std::io::Error) -> TransportError {
        TransportError::Io {
            op,
            port: port.to_string(),
            source: Arc::new(source),
        }
    }

    /// The operating system's error kind, when there is one (`BrokenPipe` when a device went).
    pub fn kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            TransportError::Io { source, .. } => Some(source.kind()),
            TransportError::Closed { .. } => None,
        }
    }
}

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

    /// Drops whatever arrived and nobody read yet (stale bytes left in the port's buffer).
    fn discard_input(&mut self) -> Result<(), TransportError> {
        Ok(())
    }

    /// A name for messages (the port path).
    fn name(&self) -> String;
}
