//! The serial link of a recorded session, played back: what today's driver writes is checked
//! line by line against the recorded host lines, and the recorded device lines answer it at
//! their recorded times. From the first line that differs nothing more is answered, so today's
//! driver times out there, as it would against a device that heard something else.

use super::format::TranscriptLine;
use crate::servo::{Transport, TransportError};

/// Where today's run first left the recorded transcript.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LineDivergence {
    /// 1-based line of `transcript.jsonl`, or the line count + 1 when the recording ended.
    pub line: usize,
    /// The recorded line ("tx GET"), or `None` when the recording has no more lines.
    pub recorded: Option<String>,
    /// What today's driver wrote there.
    pub today: String,
}

pub struct ReplayLink {
    lines: Vec<TranscriptLine>,
    /// The next recorded line to serve or to compare.
    next: usize,
    now_ms: u64,
    /// Recorded lines today's run reproduced (host lines written alike, device lines served).
    matching: usize,
    divergence: Option<LineDivergence>,
}

impl ReplayLink {
    pub fn new(lines: Vec<TranscriptLine>) -> ReplayLink {
        let now_ms = lines.first().map_or(0, |l| l.t_ms);
        ReplayLink {
            lines,
            next: 0,
            now_ms,
            matching: 0,
            divergence: None,
        }
    }

    /// Recorded lines in all.
    pub fn total(&self) -> usize {
        self.lines.len()
    }

    /// Recorded lines reproduced before the first divergence.
    pub fn matching(&self) -> usize {
        self.matching
    }

    pub fn divergence(&self) -> Option<&LineDivergence> {
        self.divergence.as_ref()
    }

    /// After the run: the first recorded line today's run never reached, when it ended
    /// without a divergence (the recorded session went on: its events were cut short).
    pub fn unreproduced(&self) -> Option<LineDivergence> {
        if self.divergence.is_some() {
            return None;
        }
        self.lines.get(self.next).map(|l| LineDivergence {
            line: self.next + 1,
            recorded: Some(format!("{} {}", l.dir, l.line)),
            today: "nothing more (today's run had ended)".to_string(),
        })
    }

    fn diverge(&mut self, today: &str) {
        if self.divergence.is_none() {
            self.divergence = Some(LineDivergence {
                line: self.next + 1,
                recorded: self
                    .lines
                    .get(self.next)
                    .map(|l| format!("{} {}", l.dir, l.line)),
                today: format!("tx {today}"),
            });
        }
    }

    /// Device lines the driver did not wait for before it spoke again are passed over (a
    /// reply it read past a deadline); they are not counted as reproduced.
    fn skip_unread_rx(&mut self) {
        while self.lines.get(self.next).is_some_and(|l| l.dir == "rx") {
            self.next += 1;
        }
    }
}

impl Transport for ReplayLink {
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        for line in String::from_utf8_lossy(bytes).split(['\n', '\r']) {
            if line.is_empty() || self.divergence.is_some() {
                continue;
            }
            self.skip_unread_rx();
            match self.lines.get(self.next) {
                Some(recorded) if recorded.line == line => {
                    self.now_ms = self.now_ms.max(recorded.t_ms);
                    self.matching += 1;
                    self.next += 1;
                }
                _ => self.diverge(line),
            }
        }
        Ok(())
    }

    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        if self.divergence.is_none()
            && let Some(l) = self.lines.get(self.next)
            && l.dir == "rx"
            && l.t_ms <= deadline_ms.max(self.now_ms)
        {
            self.now_ms = self.now_ms.max(l.t_ms);
            self.matching += 1;
            self.next += 1;
            let mut bytes = l.line.clone().into_bytes();
            bytes.extend_from_slice(b"\r\n");
            return Ok(bytes);
        }
        // Nothing (more) was recorded before the deadline: time passes to it.
        self.now_ms = self.now_ms.max(deadline_ms);
        Ok(Vec::new())
    }

    fn now_ms(&mut self) -> u64 {
        self.now_ms
    }

    /// A recorded session cannot reset its board again.
    fn reopen(&mut self) -> Result<(), TransportError> {
        Err(TransportError::Closed { port: self.name() })
    }

    fn name(&self) -> String {
        "the recorded transcript".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(t_ms: u64, dir: &str, text: &str) -> TranscriptLine {
        TranscriptLine {
            t_ms,
            dir: dir.into(),
            line: text.into(),
        }
    }

    #[test]
    fn recorded_replies_answer_the_same_lines_at_their_times() {
        let mut link = ReplayLink::new(vec![
            line(10, "tx", "GET"),
            line(14, "rx", "RAW: 'GET'"),
            line(15, "rx", "ANGLES 0 0 0 0 0 0"),
        ]);
        link.write(b"GET\n").unwrap();
        assert_eq!(link.read(1000).unwrap(), b"RAW: 'GET'\r\n");
        assert_eq!(link.now_ms(), 14);
        assert_eq!(link.read(1000).unwrap(), b"ANGLES 0 0 0 0 0 0\r\n");
        assert!(link.read(1000).unwrap().is_empty());
        assert_eq!(link.now_ms(), 1000);
        assert_eq!((link.matching(), link.total()), (3, 3));
        assert!(link.divergence().is_none());
    }

    #[test]
    fn a_reply_recorded_after_the_deadline_is_not_there_yet() {
        let mut link = ReplayLink::new(vec![line(0, "tx", "GET"), line(500, "rx", "READY")]);
        link.write(b"GET\n").unwrap();
        assert!(link.read(100).unwrap().is_empty());
        assert_eq!(link.read(600).unwrap(), b"READY\r\n");
    }

    #[test]
    fn the_first_differing_line_is_the_divergence_and_nothing_answers_after_it() {
        let mut link = ReplayLink::new(vec![
            line(0, "tx", "SET 1 0 0 0 0 0"),
            line(5, "rx", "RAW: 'SET 1 0 0 0 0 0'"),
        ]);
        link.write(b"SET 2 0 0 0 0 0\n").unwrap();
        assert!(link.read(10_000).unwrap().is_empty());
        assert_eq!(
            link.divergence(),
            Some(&LineDivergence {
                line: 1,
                recorded: Some("tx SET 1 0 0 0 0 0".into()),
                today: "tx SET 2 0 0 0 0 0".into(),
            })
        );
        assert_eq!(link.matching(), 0);
    }

    #[test]
    fn recorded_lines_today_never_reached_are_named() {
        let mut link = ReplayLink::new(vec![
            line(0, "tx", "GET"),
            line(4, "rx", "ANGLES 0 0 0 0 0 0"),
            line(9, "tx", "SET 1 0 0 0 0 0"),
        ]);
        link.write(b"GET\n").unwrap();
        assert_eq!(link.read(100).unwrap(), b"ANGLES 0 0 0 0 0 0\r\n");
        let d = link.unreproduced().unwrap();
        assert_eq!(
            (d.line, d.recorded.as_deref()),
            (3, Some("tx SET 1 0 0 0 0 0"))
        );
        link.write(b"SET 1 0 0 0 0 0\n").unwrap();
        assert!(link.unreproduced().is_none());
    }

    #[test]
    fn writing_past_the_end_of_the_recording_diverges() {
        let mut link = ReplayLink::new(vec![line(0, "tx", "GET")]);
        link.write(b"GET\nGET\n").unwrap();
        let d = link.divergence().unwrap();
        assert_eq!((d.line, d.recorded.as_deref()), (2, None));
    }
}
