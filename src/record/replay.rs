//! Reads a recorded session back and plays its frames through today's pipeline: a frame matches
//! when today's detections reproduce the recorded ones. A damaged or partial recording is a
//! clear error naming the file (and line) and what is wrong, never a panic.

use super::format::{FrameRecord, RecordedDetection, detections_match};
use crate::camera::Frame;
use crate::config::Config;
use std::path::{Path, PathBuf};

/// Detections of today's pipeline match the recorded ones within these.
pub const MATCH_PIXEL_PX: f64 = 1.0;
pub const MATCH_ROBOT_MM: f64 = 1.0;

/// `detections.jsonl`, read through the guarded reader: a line is about 1 KB with a dozen
/// cubes, so this holds some 60,000 survey frames, hours of sorting.
const DETECTIONS_FILE: crate::files::Guard = crate::files::Guard {
    wanted: "a recording's detections.jsonl (JSON lines)",
    limit_bytes: 64 * 1024 * 1024,
};

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{}: not a recording: {what}", dir.display())]
    NotARecording { dir: PathBuf, what: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}:{line}: {message}", path.display())]
    BadLine {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    BadFrame { path: PathBuf, message: String },
    #[error("{0}")]
    Config(#[from] crate::config::ConfigError),
    #[error("{0}")]
    File(#[from] crate::files::FileError),
    #[error("{0}")]
    Image(#[from] crate::camera::ImageError),
    #[error("{}: the pipeline failed: {message}", path.display())]
    Pipeline { path: PathBuf, message: String },
}

pub struct Recording {
    dir: PathBuf,
    pub config: Config,
    pub frames: Vec<FrameRecord>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct ReplaySummary {
    pub frames: usize,
    pub frames_matching: usize,
}

impl Recording {
    /// Opens `dir`: its config must load and every detections line must parse.
    pub fn open(dir: &Path) -> Result<Recording, ReplayError> {
        let config_path = dir.join("config.toml");
        if !config_path.is_file() {
            return Err(ReplayError::NotARecording {
                dir: dir.to_path_buf(),
                what: "no config.toml".into(),
            });
        }
        let config = Config::load(&config_path)?;
        let path = dir.join("detections.jsonl");
        let text = crate::files::read_text(&path, DETECTIONS_FILE)?;
        let mut frames = Vec::new();
        for (i, l) in text.lines().enumerate() {
            if l.trim().is_empty() {
                continue;
            }
            let record: FrameRecord =
                serde_json::from_str(l).map_err(|e| ReplayError::BadLine {
                    path: path.clone(),
                    line: i + 1,
                    message: e.to_string(),
                })?;
            frames.push(record);
        }
        if !text.is_empty() && !text.ends_with('\n') {
            return Err(ReplayError::BadLine {
                path,
                line: text.lines().count(),
                message: "the last line is cut short (the recording was interrupted)".into(),
            });
        }
        Ok(Recording {
            dir: dir.to_path_buf(),
            config,
            frames,
        })
    }

    /// Plays every frame through `detect` (today's pipeline) and counts the matches.
    pub fn replay(
        &self,
        mut detect: impl FnMut(&Frame, &[f64; 5]) -> Result<Vec<RecordedDetection>, String>,
    ) -> Result<ReplaySummary, ReplayError> {
        let mut matching = 0;
        for record in &self.frames {
            let path = self.dir.join(&record.frame);
            let mut frame = read_png(&path)?;
            frame.timestamp_ms = record.timestamp_ms;
            let today =
                detect(&frame, &record.joints_deg).map_err(|message| ReplayError::Pipeline {
                    path: path.clone(),
                    message,
                })?;
            if detections_match(&record.detections, &today, MATCH_PIXEL_PX, MATCH_ROBOT_MM) {
                matching += 1;
            }
        }
        Ok(ReplaySummary {
            frames: self.frames.len(),
            frames_matching: matching,
        })
    }
}

/// A recorded PNG as a BGR frame, read through the guarded image reader: its header's size
/// is checked against the largest frame the config allows before it is decoded.
pub fn read_png(path: &Path) -> Result<Frame, ReplayError> {
    use crate::camera::ImageError;
    crate::camera::read_image(path, crate::camera::SizeRule::at_most_max()).map_err(|e| match e {
        ImageError::File(crate::files::FileError::Missing { .. }) => ReplayError::BadFrame {
            path: path.to_path_buf(),
            message: "the frame is missing".into(),
        },
        other => ReplayError::Image(other),
    })
}
