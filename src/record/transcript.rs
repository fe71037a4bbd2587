//! A [`Transport`] that keeps a transcript of every line crossing it, for recordings: in its
//! own list (a headless run takes the lines between actions), or in a shared sink that another
//! thread switches on and drains (the console, whose bus runs on its own thread).

use super::format::TranscriptLine;
use crate::servo::codec::LineFramer;
use crate::servo::{Transport, TransportError};
use std::sync::{Arc, Mutex};

/// Where a shared transcript goes: `None` while nobody records (nothing is kept).
pub type TranscriptSink = Arc<Mutex<Option<Vec<TranscriptLine>>>>;

enum Lines {
    Own(Vec<TranscriptLine>),
    Shared(TranscriptSink),
}

impl Lines {
    fn push(&mut self, line: TranscriptLine) {
        match self {
            Lines::Own(v) => v.push(line),
            Lines::Shared(sink) => {
                if let Ok(mut guard) = sink.lock()
                    && let Some(v) = guard.as_mut()
                {
                    v.push(line);
                }
            }
        }
    }
}

/// Longest line the transcript keeps whole, bytes (the firmware's lines are far shorter).
const LONGEST_LINE_BYTES: usize = 256;

pub struct RecordingTransport<T: Transport> {
    inner: T,
    rx: LineFramer,
    lines: Lines,
}

impl<T: Transport> RecordingTransport<T> {
    pub fn new(inner: T) -> Self {
        RecordingTransport {
            inner,
            rx: LineFramer::new(LONGEST_LINE_BYTES),
            lines: Lines::Own(Vec::new()),
        }
    }

    /// A transcript into `sink`, kept only while the sink is `Some`.
    pub fn shared(inner: T, sink: TranscriptSink) -> Self {
        RecordingTransport {
            inner,
            rx: LineFramer::new(LONGEST_LINE_BYTES),
            lines: Lines::Shared(sink),
        }
    }

    pub fn inner(&self) -> &T {
        &self.inner
    }

    pub fn inner_mut(&mut self) -> &mut T {
        &mut self.inner
    }

    /// The lines since the last call (none for a shared transcript: drain its sink).
    pub fn take_lines(&mut self) -> Vec<TranscriptLine> {
        match &mut self.lines {
            Lines::Own(v) => std::mem::take(v),
            Lines::Shared(_) => Vec::new(),
        }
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
