//! Writes a session as it happens. Every record is a whole line, flushed at once, so that a run
//! that dies leaves a recording that is complete up to its last record.

use super::error::RecordError;
use super::format::{EventRecord, FrameRecord, RecordedDetection, TranscriptLine};
use crate::camera::Frame;
use crate::files::{create_dir_new, create_new};
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

#[derive(Debug)]
pub struct Recorder {
    dir: PathBuf,
    detections: BufWriter<File>,
    transcript: BufWriter<File>,
    events: BufWriter<File>,
    frames: u64,
    steps: u64,
}

impl Recorder {
    /// Starts a session in `dir` with the config text the run uses. `dir` is created, or
    /// must be an empty directory (not a link to one); every file in it is created new, so
    /// nothing is ever appended to an old session or written through a planted link.
    pub fn create(dir: &Path, config_text: &str) -> Result<Recorder, RecordError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| RecordError::Io { path, source }
        };
        super::session_dir::prepare(dir)?;
        let frames = dir.join("frames");
        create_dir_new(&frames).map_err(io(&frames))?;
        let config_path = dir.join("config.toml");
        let mut config = create_new(&config_path).map_err(io(&config_path))?;
        config
            .write_all(config_text.as_bytes())
            .and_then(|()| config.flush())
            .map_err(io(&config_path))?;
        let open = |name: &str| {
            let path = dir.join(name);
            create_new(&path).map(BufWriter::new).map_err(io(&path))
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

/// Encodes the frame as PNG in memory and writes it to a new file: OpenCV's own `imwrite`
/// would follow a link planted at the name and truncate its target.
fn write_png(frame: &Frame, path: &Path) -> Result<(), RecordError> {
    let image = |message: String| RecordError::Image {
        path: path.to_path_buf(),
        message,
    };
    let mat = frame.to_mat().map_err(|e| image(e.to_string()))?;
    let mut png = opencv::core::Vector::<u8>::new();
    let encoded = opencv::imgcodecs::imencode(".png", &mat, &mut png, &opencv::core::Vector::new())
        .map_err(|e| image(e.to_string()))?;
    if !encoded {
        return Err(image("OpenCV could not encode it".into()));
    }
    let io = |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = create_new(path).map_err(io)?;
    file.write_all(png.as_slice()).map_err(io)?;
    file.flush().map_err(io)
}
