//! Reads a recorded session back and plays its frames through today's pipeline: a frame matches
//! when today's detections reproduce the recorded ones. A damaged or partial recording is a
//! clear error naming the file (and line) and what is wrong, never a panic: every file is
//! read whole and checked before anything is replayed (a frame named outside the recording,
//! joint angles the arm cannot take, a frame of another size than the recorded camera's).

use super::format::{
    EventRecord, FrameRecord, RecordedDetection, TranscriptLine, detections_match,
};
use crate::camera::Frame;
use crate::config::Config;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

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
    #[error(
        "{}: a link to {} outside the recording: a recording's files are its own",
        path.display(), target.display()
    )]
    LinkOut { path: PathBuf, target: PathBuf },
    #[error("{0}")]
    Config(#[from] crate::config::ConfigError),
    #[error("{0}")]
    File(#[from] crate::files::FileError),
    #[error("{0}")]
    Image(#[from] crate::camera::ImageError),
    #[error("{}: the pipeline failed: {message}", path.display())]
    Pipeline { path: PathBuf, message: String },
}

/// `events.jsonl` and `transcript.jsonl`: an action or a serial line is well under 1 KB.
const SESSION_FILE: crate::files::Guard = crate::files::Guard {
    wanted: "a recording's JSON lines",
    limit_bytes: 256 * 1024 * 1024,
};

pub struct Recording {
    dir: PathBuf,
    pub config: Config,
    pub frames: Vec<FrameRecord>,
    pub events: Vec<EventRecord>,
    pub transcript: Vec<TranscriptLine>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct ReplaySummary {
    pub frames: usize,
    pub frames_matching: usize,
}

/// One file of JSON lines, each parsed; a bad or cut-short line names its number.
fn read_lines<T: DeserializeOwned>(
    path: &Path,
    guard: crate::files::Guard,
) -> Result<Vec<(usize, T)>, ReplayError> {
    let text = crate::files::read_text(path, guard)?;
    let bad = |line: usize, message: String| ReplayError::BadLine {
        path: path.to_path_buf(),
        line,
        message,
    };
    if !text.is_empty() && !text.ends_with('\n') {
        return Err(bad(
            text.lines().count(),
            "the last line is cut short (the recording was interrupted)".into(),
        ));
    }
    let mut records = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let record = serde_json::from_str(l).map_err(|e| bad(i + 1, e.to_string()))?;
        records.push((i + 1, record));
    }
    Ok(records)
}

/// A frame's name must stay inside the recording: relative, no `..`, no link out of it.
fn frame_name_problem(dir: &Path, name: &str) -> Option<String> {
    let path = Path::new(name);
    if name.is_empty() || path.is_absolute() {
        return Some(format!("frame {name:?} is not a path inside the recording"));
    }
    if path
        .components()
        .any(|c| !matches!(c, Component::Normal(_)))
    {
        return Some(format!(
            "frame {name:?} leaves the recording (only plain names under it, no ..)"
        ));
    }
    link_out(dir, path).map(|real| {
        format!(
            "frame {name:?} is a link to {} outside the recording",
            real.display()
        )
    })
}

/// Where `name` under `dir` truly leads when that is outside `dir` (a link out of it).
fn link_out(dir: &Path, name: &Path) -> Option<PathBuf> {
    let inside = dir.canonicalize().ok()?;
    dir.join(name)
        .canonicalize()
        .ok()
        .filter(|real| !real.starts_with(&inside))
}

/// Joint angles the config's joints cannot take are not a recording of this arm.
fn joints_problem(config: &Config, joints_deg: &[f64; 5]) -> Option<String> {
    crate::joint::Joint::ARM
        .into_iter()
        .zip(joints_deg)
        .find_map(|(joint, q)| {
            let j = config.joints.get(joint);
            (!q.is_finite() || *q < j.min_deg || *q > j.max_deg).then(|| {
                format!(
                    "{joint} at {q} deg is outside joints.{joint}'s {}..{} deg",
                    j.min_deg, j.max_deg
                )
            })
        })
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
        // The recorder writes its files itself: one that is a link out of the folder is
        // another session's (or no session's) file.
        for name in [
            "config.toml",
            "detections.jsonl",
            "events.jsonl",
            "transcript.jsonl",
        ] {
            if let Some(target) = link_out(dir, Path::new(name)) {
                return Err(ReplayError::LinkOut {
                    path: dir.join(name),
                    target,
                });
            }
        }
        let config = Config::load(&config_path)?;
        let path = dir.join("detections.jsonl");
        let mut frames = Vec::new();
        // The recorder names each frame once: a name seen again is a damaged file (and 2,000
        // lines naming one frame would run the pipeline 2,000 times).
        let mut named: HashMap<String, usize> = HashMap::new();
        for (line, record) in read_lines::<FrameRecord>(&path, DETECTIONS_FILE)? {
            let problem = frame_name_problem(dir, &record.frame)
                .or_else(|| joints_problem(&config, &record.joints_deg))
                .or_else(|| {
                    named.get(&record.frame).map(|first| {
                        format!(
                            "frame {:?} is named again (first on line {first}): each recorded \
                             frame has one line",
                            record.frame
                        )
                    })
                });
            if let Some(message) = problem {
                return Err(ReplayError::BadLine {
                    path,
                    line,
                    message,
                });
            }
            named.insert(record.frame.clone(), line);
            frames.push(record);
        }
        let stored = stored_frames(&dir.join("frames"));
        if frames.is_empty() && stored > 0 {
            return Err(ReplayError::BadLine {
                path,
                line: 1,
                message: format!(
                    "no detections recorded, but frames/ holds {stored} frame(s): the file was \
                     emptied or cut"
                ),
            });
        }
        let events: Vec<EventRecord> =
            read_lines::<EventRecord>(&dir.join("events.jsonl"), SESSION_FILE)?
                .into_iter()
                .map(|(_, r)| r)
                .collect();
        let transcript_path = dir.join("transcript.jsonl");
        let mut transcript = Vec::new();
        for (line, record) in read_lines::<TranscriptLine>(&transcript_path, SESSION_FILE)? {
            if record.dir != "tx" && record.dir != "rx" {
                return Err(ReplayError::BadLine {
                    path: transcript_path,
                    line,
                    message: format!("dir {:?} is neither \"tx\" nor \"rx\"", record.dir),
                });
            }
            transcript.push(record);
        }
        // A run talks to the arm from its first step (the pose read back): steps without a
        // serial line mean the transcript was emptied.
        if transcript.is_empty() && !events.is_empty() {
            return Err(ReplayError::BadLine {
                path: transcript_path,
                line: 1,
                message: format!(
                    "no serial line recorded, but events.jsonl holds {} step(s): the file was \
                     emptied or cut",
                    events.len()
                ),
            });
        }
        Ok(Recording {
            dir: dir.to_path_buf(),
            config,
            frames,
            events,
            transcript,
        })
    }

    /// The session's directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The recorded frame of `record`, at the recorded camera's size (a frame of another size
    /// was not taken by that camera: refused, naming the file).
    pub fn frame(&self, record: &FrameRecord) -> Result<Frame, ReplayError> {
        let path = self.dir.join(&record.frame);
        let mut frame = read_png(&path)?;
        let camera = &self.config.camera;
        if (frame.width_px, frame.height_px) != (camera.width_px, camera.height_px) {
            return Err(ReplayError::BadFrame {
                path,
                message: format!(
                    "the frame is {}x{} px but the recorded [camera] is {}x{} px",
                    frame.width_px, frame.height_px, camera.width_px, camera.height_px
                ),
            });
        }
        frame.timestamp_ms = record.timestamp_ms;
        Ok(frame)
    }

    /// Plays every frame through `detect` (today's pipeline) and counts the matches.
    pub fn replay(
        &self,
        mut detect: impl FnMut(&Frame, &[f64; 5]) -> Result<Vec<RecordedDetection>, String>,
    ) -> Result<ReplaySummary, ReplayError> {
        let mut matching = 0;
        // Many lines may name one frame: each is decoded once.
        let mut decoded: HashMap<&str, Frame> = HashMap::new();
        for record in &self.frames {
            let path = self.dir.join(&record.frame);
            let mut frame = match decoded.get(record.frame.as_str()) {
                Some(f) => f.clone(),
                None => {
                    let f = self.frame(record)?;
                    decoded.insert(&record.frame, f.clone());
                    f
                }
            };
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

/// PNG files under `frames/` (none when there is no such folder).
fn stored_frames(frames: &Path) -> usize {
    std::fs::read_dir(frames).map_or(0, |entries| {
        entries
            .filter_map(Result::ok)
            .filter(|e| e.path().extension().is_some_and(|x| x == "png"))
            .count()
    })
}
