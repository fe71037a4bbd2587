//! The console's log: timestamped entries, the newest last, bounded; the log file gets every
//! entry through a cursor.

use std::collections::VecDeque;
use std::time::{SystemTime, UNIX_EPOCH};
use time::OffsetDateTime;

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

/// A wall-clock time in ms since the epoch as a UTC date and time (the `time` crate's
/// calendar); the epoch itself for a time beyond its range.
pub fn utc(at_ms: u64) -> OffsetDateTime {
    let ns = i128::from(at_ms) * 1_000_000;
    OffsetDateTime::from_unix_timestamp_nanos(ns).unwrap_or(OffsetDateTime::UNIX_EPOCH)
}

/// `hh:mm:ss.d` UTC of a wall-clock time in ms since the epoch: the Log panel's stamp.
pub fn clock_text(at_ms: u64) -> String {
    let t = utc(at_ms);
    let tenth = t.millisecond() / 100;
    format!(
        "{:02}:{:02}:{:02}.{tenth}",
        t.hour(),
        t.minute(),
        t.second()
    )
}

/// `2026-12-17T15:42:57.123Z`: the log file's stamp, date and time UTC (RFC 3339, ms).
pub fn date_time_text(at_ms: u64) -> String {
    let t = utc(at_ms);
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second(),
        t.millisecond()
    )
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

    #[test]
    fn the_file_s_stamp_carries_the_date() {
        assert_eq!(date_time_text(0), "1970-01-01T00:00:00.000Z");
        // 2026-12-16 23:15:02.5 UTC, and a leap day.
        assert_eq!(
            date_time_text(1_797_462_902_500),
            "2026-12-16T23:15:02.500Z"
        );
        assert_eq!(date_time_text(951_782_400_007), "2000-02-29T00:00:00.007Z");
    }
}
