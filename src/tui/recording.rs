//! The console's session recording (the record key): the frames the sort engine looked at
//! with their detections, the serial transcript, the engine's steps and the config in force,
//! in the format `visarm replay` reads. Each session gets a new directory named by its start.

use super::console_run::Steps;
use crate::config::Config;
use crate::record::transcript::TranscriptSink;
use crate::record::{RecordError, Recorder};
use std::path::{Path, PathBuf};

pub struct ConsoleRecording {
    recorder: Recorder,
    sink: TranscriptSink,
}

impl ConsoleRecording {
    /// Starts a session under `base` (`base/<UTC start>`), and the transcript with it.
    pub fn start(
        base: &Path,
        config: &Config,
        sink: TranscriptSink,
        started: &str,
    ) -> Result<ConsoleRecording, RecordError> {
        let dir = base.join(started);
        let text = toml::to_string(config).map_err(|e| RecordError::Io {
            path: dir.join("config.toml"),
            source: std::io::Error::other(e),
        })?;
        let recorder = Recorder::create(&dir, &text)?;
        if let Ok(mut lines) = sink.lock() {
            *lines = Some(Vec::new());
        }
        Ok(ConsoleRecording { recorder, sink })
    }

    pub fn dir(&self) -> &Path {
        self.recorder.dir()
    }

    /// Writes what happened since the last call.
    pub fn collect(&mut self, steps: Steps) -> Result<(), RecordError> {
        if let Some((frame, joints_deg, detections)) = steps.frame {
            self.recorder.frame(&frame, joints_deg, detections)?;
        }
        let lines = match self.sink.lock() {
            Ok(mut guard) => guard.as_mut().map(std::mem::take).unwrap_or_default(),
            Err(_) => Vec::new(),
        };
        self.recorder.transcript(&lines)?;
        for (action, outcome) in steps.done {
            self.recorder.event(action, outcome)?;
        }
        Ok(())
    }

    /// Writes the rest and ends the transcript; the session's directory.
    pub fn stop(mut self, last: Steps) -> Result<PathBuf, RecordError> {
        let result = self.collect(last);
        if let Ok(mut lines) = self.sink.lock() {
            *lines = None;
        }
        result.map(|()| self.recorder.dir().to_path_buf())
    }
}

/// `20261216-231502`: a recording's directory name from a wall-clock time, ms since the epoch.
pub fn session_name(wall_ms: u64) -> String {
    let secs = wall_ms / 1000;
    let (days, rest) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60
    )
}

/// Gregorian date of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::session_name;

    #[test]
    fn session_names_are_utc_date_and_time() {
        assert_eq!(session_name(0), "19700101-000000");
        // 2026-12-16 23:15:02 UTC
        assert_eq!(session_name(1_797_462_902_000), "20261216-231502");
        // A leap day.
        assert_eq!(session_name(951_782_400_000), "20000229-000000");
    }
}
