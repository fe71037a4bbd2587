//! The running console: everything the loop ([`super::event_loop`]) and the effect interpreter
//! ([`super::effects`]) work on, made by the wiring ([`super::run`]) and taken apart by it when
//! the loop ends.

use super::log_file::LogFile;
use super::options::BackendChoice;
use super::state::App;
use super::theme::Theme;
use crate::camera::feed::{CameraFeed, Clock};
use crate::config::Config;
use crate::record::transcript::TranscriptSink;
use crate::servo::BusWorker;
use crate::sim::backend::Truth;
use crate::sim::camera::SimSource;
use crate::sim::clock::SimClock;

/// The simulator's handles the loop keeps after the rig moved into the bus thread.
pub(super) struct SimHandles {
    pub truth: Truth,
    pub clock: SimClock,
    pub camera: Option<SimSource>,
}

pub(super) struct Console {
    pub app: App,
    /// The config the console started with: its pacing and the sort engine's setup (the
    /// offsets tuned since live in `app.config`).
    pub config: Config,
    pub backend: BackendChoice,
    pub theme: Theme,
    /// The servo bus thread: from the start on the simulator, after connecting on a real arm.
    pub worker: Option<BusWorker>,
    pub sim: Option<SimHandles>,
    /// The clock the sort run and the frames share.
    pub clock: Clock,
    /// `--camera`: a real camera or a folder, on its own thread.
    pub feed: Option<CameraFeed>,
    /// The serial transcript a recording drains.
    pub transcript: TranscriptSink,
    pub log_file: LogFile,
}
