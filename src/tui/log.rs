//! The console's log: timestamped entries, the newest last, bounded; the log file gets every
//! entry through a cursor.

use std::collections::VecDeque;
use std::time::{SystemTime, UNIX_EPOCH};

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Segment by segment detail.
    Detail,
    Info,
    Warn,
    Error,
}

impl Level {
    pub fn tag(self) -> &'static str {
        match self {
            Level::Detail => "   ",
            Level::Info => "   ",
            Level::Warn => "WRN",
            Level::Error => "ERR",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Wall clock, ms since the Unix epoch.
    pub at_ms: u64,
    pub level: Level,
    pub text: String,
}

#[derive(Debug, Clone)]
pub struct Log {
    entries: VecDeque<Entry>,
    capacity: usize,
    /// Number of the oldest entry kept.
    first: u64,
    /// Entries scrolled back from the newest (0 follows the newest).
    pub scroll: usize,
}

impl Log {
    pub fn new(capacity: usize) -> Log {
        Log {
            entries: VecDeque::new(),
            capacity: capacity.max(1),
            first: 0,
            scroll: 0,
        }
    }

    pub fn push(&mut self, at_ms: u64, level: Level, text: impl Into<String>) {
        if self.entries.len() >= self.capacity {
            self.entries.pop_front();
            self.first += 1;
        }
        self.entries.push_back(Entry {
            at_ms,
            level,
            text: text.into(),
        });
        if self.scroll > 0 {
            // Keep looking at the same entries while scrolled back.
            self.scroll = (self.scroll + 1).min(self.entries.len().saturating_sub(1));
        }
    }

    pub fn entries(&self) -> &VecDeque<Entry> {
        &self.entries
    }

    /// Entries numbered `cursor` and later, and the next cursor.
    pub fn since(&self, cursor: u64) -> (impl Iterator<Item = &Entry>, u64) {
        let skip = usize::try_from(cursor.saturating_sub(self.first)).unwrap_or(usize::MAX);
        (
            self.entries.iter().skip(skip),
            self.first + self.entries.len() as u64,
        )
    }

    pub fn scroll_by(&mut self, delta: isize) {
        let max = self.entries.len().saturating_sub(1);
        self.scroll = self.scroll.saturating_add_signed(delta).min(max);
    }

    pub fn last(&self) -> Option<&Entry> {
        self.entries.back()
    }
}

/// `hh:mm:ss.d` UTC of a wall-clock time in ms since the epoch.
pub fn clock_text(at_ms: u64) -> String {
    let day_ms = at_ms % 86_400_000;
    let (h, m) = (day_ms / 3_600_000, (day_ms / 60_000) % 60);
    let (s, tenth) = ((day_ms / 1000) % 60, (day_ms / 100) % 10);
    format!("{h:02}:{m:02}:{s:02}.{tenth}")
}

/// Wall clock, ms since the epoch: the time of every entry and of every event the loop
/// handles.
pub fn wall_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_with_a_cursor_that_survives_dropping() {
        let mut log = Log::new(3);
        for i in 0..5 {
            log.push(i, Level::Info, format!("e{i}"));
        }
        assert_eq!(log.entries().len(), 3);
        let (new, next) = log.since(3);
        let texts: Vec<&str> = new.map(|e| e.text.as_str()).collect();
        assert_eq!(texts, ["e3", "e4"]);
        assert_eq!(next, 5);
        let (old, _) = log.since(0);
        assert_eq!(old.count(), 3, "dropped entries are gone, the rest comes");
    }

    #[test]
    fn clock_text_is_utc_time_of_day() {
        assert_eq!(
            clock_text(((13 * 60 + 5) * 60 + 9) * 1000 + 250),
            "13:05:09.2"
        );
    }
}
