//! What reaches [`super::update::update`] and what it asks the loop to do.

use super::action::SortKey;
use super::engine::EngineView;
use super::save_diff::DiffLine;
use super::state::TruthView;
use crate::joint::Joint;
use crate::servo::{BusCommand, BusEvent};
use ratatui::crossterm::event::KeyEvent;

/// A signal from the operating system, fed into the same queue as the keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGHUP: the SSH session dropped.
    HangUp,
    /// SIGTERM.
    Terminate,
    /// SIGINT from outside (Ctrl-C itself is a key in raw mode).
    Interrupt,
    /// Another terminating signal (SIGQUIT, SIGUSR1, SIGALRM, ...), by number.
    Other(i32),
}

#[derive(Debug, Clone)]
pub enum Event {
    Key(KeyEvent),
    Bus(BusEvent),
    /// Where the simulated arm truly is (only on the simulator).
    Truth(TruthView),
    /// Frames per second the camera delivered lately; `None`: no camera.
    CameraRate(Option<f64>),
    /// A recording started or stopped (`Ok`: its directory) or could not (why).
    Recording {
        on: bool,
        result: Result<String, String>,
    },
    /// The `--camera` source ended (a folder's last image, an unplugged camera): why.
    CameraEnded(String),
    Signal(Signal),
    /// The diff a save would make, prepared by the loop (reading the file is I/O).
    SaveDiff {
        offsets: Vec<(Joint, f64)>,
        diff: Result<Vec<DiffLine>, String>,
    },
    /// The save happened (`Ok`: path of the backup) or failed.
    Saved {
        offsets: Vec<(Joint, f64)>,
        result: Result<String, String>,
    },
    /// Opening a real arm's port failed.
    ConnectFailed(String),
    /// The sort engine's newest snapshot.
    Engine(EngineView),
    /// What the camera sees now (live detections), or why the frame could not be read.
    Live(Result<super::live_detect::LiveDetections, String>),
    /// A board registration held against the model (the tuning gauge).
    Gauge(super::gauge::GaugeShown),
    /// The calibration's panel changed.
    Calibration(super::calibration::CalibrationView),
    /// The calibration finished: its report and what a write would change.
    Calibrated(Box<super::calibration::CalibrationDone>),
    /// The diff writing the calibration would make, prepared by the loop.
    CalibrationDiff(Result<Vec<DiffLine>, String>),
    /// The calibration was written (`Ok`: path of the backup) or not.
    CalibrationSaved(Result<String, String>),
    /// Log lines from the other threads: the sort run's, and every `tracing` event (the
    /// bus, the camera, the vision; `log_layer.rs`).
    Log(Vec<(super::log::Level, String)>),
    /// A thread other than the main one panicked (the panic hook sends this instead of
    /// printing over the screen).
    Panicked {
        thread: String,
        message: String,
    },
    Resize,
}

#[derive(Debug, Clone)]
pub enum Effect {
    Bus(BusCommand),
    /// `BusWorker::stop`: raise the flag the running move checks between segments.
    SoftStop,
    SetTimeScale(f64),
    /// Read the config file and work out the diff of saving these offsets.
    PrepareSave(Vec<(Joint, f64)>),
    /// Write these offsets into the config file (atomic, with a backup, comments kept).
    Save(Vec<(Joint, f64)>),
    /// Open the real arm's port (the Uno resets) and start the bus.
    Connect,
    Engine(SortKey),
    /// Start (`true`) or stop a session recording.
    Record(bool),
    /// Register the empty board from the next frame, taken with the arm at these joints.
    Register([f64; 5]),
    /// Start the calibration, or step, run, pause or abort it (on the sort thread).
    Calibrate(super::calibration::CalibrateCommand),
    /// Read the config file and work out the diff of these calibration edits.
    PrepareCalibrationSave(Vec<crate::config::edit::Edit>),
    /// Write the calibration's edits into the config file (atomic, backup, comments kept).
    SaveCalibration(Vec<crate::config::edit::Edit>),
    /// An offset changed: the bus's gate and the sort engine's planner take the config's
    /// offsets from the next move on.
    Retune,
    Quit,
}
