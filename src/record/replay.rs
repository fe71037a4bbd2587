//! Reads a recorded session back and plays its frames through today's pipeline: a frame matches
//! when today's detections reproduce the recorded ones. A damaged or partial recording is a
//! clear error naming the file (and line) and what is wrong, never a panic.

use super::format::{FrameRecord, RecordedDetection, detections_match};
use crate::camera::Frame;
use crate::config::Config;
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// Detections of today's pipeline match the recorded ones within these.
pub const MATCH_PIXEL_PX: f64 = 1.0;
pub const MATCH_ROBOT_MM: f64 = 1.0;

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
        let text = std::fs::read_to_string(&path).map_err(|source| ReplayError::Io {
            path: path.clone(),
            source,
        })?;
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

/// A recorded PNG as a BGR frame.
pub fn read_png(path: &Path) -> Result<Frame, ReplayError> {
    let bad = |message: String| ReplayError::BadFrame {
        path: path.to_path_buf(),
        message,
    };
    if !path.is_file() {
        return Err(bad("the frame is missing".into()));
    }
    let name = path
        .to_str()
        .ok_or_else(|| bad("the path is not UTF-8".into()))?;
    let mat = opencv::imgcodecs::imread(name, opencv::imgcodecs::IMREAD_COLOR)
        .map_err(|e| bad(e.to_string()))?;
    if mat.empty() {
        return Err(bad("not a readable image".into()));
    }
    let (width, height) = (mat.cols(), mat.rows());
    let bytes = mat.data_bytes().map_err(|e| bad(e.to_string()))?;
    Ok(Frame {
        width_px: u32::try_from(width).map_err(|e| bad(e.to_string()))?,
        height_px: u32::try_from(height).map_err(|e| bad(e.to_string()))?,
        bgr: bytes.to_vec(),
        seq: 0,
        timestamp_ms: 0,
    })
}
