//! Writes a session as it happens. Every record is a whole line, flushed at once, so that a run
//! that dies leaves a recording that is complete up to its last record.

use super::format::{EventRecord, FrameRecord, RecordedDetection, TranscriptLine};
use crate::camera::Frame;
use serde::Serialize;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} already holds a recording: choose a new directory", path.display())]
    Exists { path: PathBuf },
    #[error("cannot write frame {}: {message}", path.display())]
    Image { path: PathBuf, message: String },
}

pub struct Recorder {
    dir: PathBuf,
    detections: BufWriter<File>,
    transcript: BufWriter<File>,
    events: BufWriter<File>,
    frames: u64,
    steps: u64,
}

impl Recorder {
    /// Starts a session in `dir` (created; refused if it already holds one) with the config
    /// text the run uses.
    pub fn create(dir: &Path, config_text: &str) -> Result<Recorder, RecordError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| RecordError::Io { path, source }
        };
        let config_path = dir.join("config.toml");
        if config_path.exists() {
            return Err(RecordError::Exists {
                path: dir.to_path_buf(),
            });
        }
        let frames = dir.join("frames");
        std::fs::create_dir_all(&frames).map_err(io(&frames))?;
        std::fs::write(&config_path, config_text).map_err(io(&config_path))?;
        let open = |name: &str| {
            let path = dir.join(name);
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map(BufWriter::new)
                .map_err(io(&path))
        };
        Ok(Recorder {
            dir: dir.to_path_buf(),
            detections: open("detections.jsonl")?,
            transcript: open("transcript.jsonl")?,
            events: open("events.jsonl")?,
            frames: 0,
            steps: 0,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// A survey frame and its detections.
    pub fn frame(
        &mut self,
        frame: &Frame,
        joints_deg: [f64; 5],
        detections: Vec<RecordedDetection>,
    ) -> Result<(), RecordError> {
        self.frames += 1;
        let name = format!("frames/{:06}.png", self.frames);
        let path = self.dir.join(&name);
        write_png(frame, &path)?;
        let record = FrameRecord {
            frame: name,
            joints_deg,
            timestamp_ms: frame.timestamp_ms,
            detections,
        };
        let file = self.dir.join("detections.jsonl");
        line(&mut self.detections, &record, &file)
    }

    pub fn transcript(&mut self, lines: &[TranscriptLine]) -> Result<(), RecordError> {
        let file = self.dir.join("transcript.jsonl");
        for l in lines {
            line(&mut self.transcript, l, &file)?;
        }
        Ok(())
    }

    pub fn event(&mut self, action: String, outcome: String) -> Result<(), RecordError> {
        self.steps += 1;
        let record = EventRecord {
            step: self.steps,
            action,
            outcome,
        };
        let file = self.dir.join("events.jsonl");
        line(&mut self.events, &record, &file)
    }
}

fn line<T: Serialize>(
    out: &mut BufWriter<File>,
    record: &T,
    path: &Path,
) -> Result<(), RecordError> {
    let io = |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    };
    let text = serde_json::to_string(record).map_err(|e| io(std::io::Error::other(e)))?;
    writeln!(out, "{text}").map_err(io)?;
    out.flush().map_err(io)
}

fn write_png(frame: &Frame, path: &Path) -> Result<(), RecordError> {
    let image = |message: String| RecordError::Image {
        path: path.to_path_buf(),
        message,
    };
    let mat = frame.to_mat().map_err(|e| image(e.to_string()))?;
    let name = path
        .to_str()
        .ok_or_else(|| image("the path is not UTF-8".into()))?;
    let written = opencv::imgcodecs::imwrite(name, &mat, &opencv::core::Vector::new())
        .map_err(|e| image(e.to_string()))?;
    if written {
        Ok(())
    } else {
        Err(image("OpenCV could not encode it".into()))
    }
}
