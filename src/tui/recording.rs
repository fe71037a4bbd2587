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

/// `20261216-231502`: a recording's directory name from a wall-clock time, ms since the epoch
/// (UTC).
pub fn session_name(wall_ms: u64) -> String {
    let t = super::log::utc(wall_ms);
    format!(
        "{:04}{:02}{:02}-{:02}{:02}{:02}",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second()
    )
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
