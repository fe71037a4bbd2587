//! A [`Transport`] that keeps a transcript of every line crossing it, for recordings.

use super::format::TranscriptLine;
use crate::servo::codec::LineFramer;
use crate::servo::{Transport, TransportError};

/// Longest line the transcript keeps whole, bytes (the firmware's lines are far shorter).
const LONGEST_LINE_BYTES: usize = 256;

pub struct RecordingTransport<T: Transport> {
    inner: T,
    rx: LineFramer,
    lines: Vec<TranscriptLine>,
}

impl<T: Transport> RecordingTransport<T> {
    pub fn new(inner: T) -> Self {
        RecordingTransport {
            inner,
            rx: LineFramer::new(LONGEST_LINE_BYTES),
            lines: Vec::new(),
        }
    }

    pub fn inner(&self) -> &T {
        &self.inner
    }

    pub fn inner_mut(&mut self) -> &mut T {
        &mut self.inner
    }

    /// The lines since the last call.
    pub fn take_lines(&mut self) -> Vec<TranscriptLine> {
        std::mem::take(&mut self.lines)
    }
}

impl<T: Transport> Transport for RecordingTransport<T> {
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        let t_ms = self.inner.now_ms();
        for line in String::from_utf8_lossy(bytes).split(['\n', '\r']) {
            if !line.is_empty() {
                self.lines.push(TranscriptLine {
                    t_ms,
                    dir: "tx".into(),
                    line: line.to_string(),
                });
            }
        }
        self.inner.write(bytes)
    }

    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        let bytes = self.inner.read(deadline_ms)?;
        let t_ms = self.inner.now_ms();
        for line in self.rx.push(&bytes) {
            self.lines.push(TranscriptLine {
                t_ms,
                dir: "rx".into(),
                line,
            });
        }
        Ok(bytes)
    }

    fn now_ms(&mut self) -> u64 {
        self.inner.now_ms()
    }

    fn reopen(&mut self) -> Result<(), TransportError> {
        self.rx.clear();
        self.inner.reopen()
    }

    fn discard_input(&mut self) -> Result<(), TransportError> {
        self.inner.discard_input()
    }

    fn name(&self) -> String {
        self.inner.name()
    }
}
