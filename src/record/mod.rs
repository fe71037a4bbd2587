//! Recorded sessions under `recordings/`: the frames (PNG), the serial transcript, the engine's
//! actions and outcomes, the detections of every survey frame (JSON lines) and the config used
//! (TOML), so that a run can be looked at afterwards and replayed through today's pipeline.
//!
//! Layout of a session directory:
//! - `config.toml`: the config text the session ran with
//! - `frames/NNNNNN.png`: the survey frames
//! - `detections.jsonl`: one [`FrameRecord`] per frame
//! - `transcript.jsonl`: one [`TranscriptLine`] per line on the serial link
//! - `events.jsonl`: one [`EventRecord`] per engine action

mod error;
pub mod format;
pub mod replay;
pub mod replay_link;
pub mod retell;
mod session_dir;
pub mod transcript;
pub mod writer;

pub use error::RecordError;
pub use format::{EventRecord, FrameRecord, RecordedDetection, TranscriptLine};
pub use replay::{Recording, ReplayError, ReplaySummary};
pub use transcript::RecordingTransport;
pub use writer::Recorder;
