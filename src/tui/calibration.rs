//! What the console shows of a calibration (`visarm calibrate-arm` step by step), as plain
//! snapshots: the sort thread runs it (`calibration_run.rs`) and sends a [`CalibrationView`]
//! after each change and a [`CalibrationDone`] at its end; the console answers the
//! calibration keys with `Effect::Calibrate`.

use super::action::SortKey;
use super::log::Level;
use crate::calibrate_arm::ViewRecord;
use crate::config::Config;
use crate::config::edit::Edit;
use crate::servo::ServoDeg;

/// What the console asks of the calibration on the sort thread.
#[derive(Debug, Clone)]
pub enum CalibrateCommand {
    /// Start one with this config (the offsets in force), the arm standing at `pose`.
    Start {
        config: Box<Config>,
        pose: Option<ServoDeg>,
    },
    /// `n` one view, `r` run, `p` pause, `x`/Esc abort.
    Key(SortKey),
}

/// The calibration as the panel shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationView {
    /// Still running (not finished, failed or aborted).
    pub active: bool,
    /// `waiting for a step`, `running: moving`, `paused`, `finished`, `failed: ...`.
    pub state: String,
    /// Views in all (the survey pose, the fitted and the held-out ones).
    pub total: usize,
    /// The views so far, the one being measured last.
    pub views: Vec<ViewRecord>,
    /// The running fit: offsets q1..q4 (deg) and the residual (px RMS), after the last
    /// fitted view.
    pub fit: Option<([f64; 4], f64)>,
}

/// How a calibration ended.
#[derive(Debug, Clone)]
pub struct CalibrationDone {
    /// The report, line by line, for the Log (the CLI's text answer).
    pub lines: Vec<(Level, String)>,
    /// Why it must not be written; empty: it may be.
    pub refusals: Vec<String>,
    /// The config edits a write makes.
    pub edits: Vec<Edit>,
    /// The config in force as it is after the write.
    pub config: Box<Config>,
}
