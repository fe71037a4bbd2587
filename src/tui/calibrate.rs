//! The calibration's part of [`super::update::update`], without I/O: the key that starts it
//! (after a question), the keys that step, run, pause and abort it while it owns the arm, its
//! report in the Log, and the write of its result (the diff, then `y`) through the same save
//! as the offsets', after which the console's config, arm model and the bus's gate take the
//! new values.

use super::action::{KeyAction, SortKey};
use super::calibration::{CalibrateCommand, CalibrationDone, CalibrationView};
use super::event::Effect;
use super::log::Level;
use super::state::{App, LinkStatus, Prompt, Tab, of_mut};
use crate::joint::Joint;
use crate::kinematics::Arm;

/// The calibrate key: the question first (the arm moves through this many views; the board
/// must be empty), once the arm may move and the camera can see.
pub fn start(app: &mut App) -> Vec<Effect> {
    let refusal = if !app.engine.available {
        Some("no camera (or its vision did not start): the calibration measures with it".into())
    } else if !matches!(app.link, LinkStatus::Ready) || app.is_moving() {
        Some("the arm must be connected and standing".to_string())
    } else if app.stop_latched {
        let key = app.keymap.key_for(KeyAction::SoftStop);
        Some(format!("the soft stop is latched ({key} releases it)"))
    } else if matches!(app.engine.state.as_str(), "running" | "stepping") {
        let key = app.keymap.key_for(KeyAction::Sort(SortKey::Pause));
        Some(format!("the sort run is under way ({key} pauses it)"))
    } else {
        None
    };
    if let Some(why) = refusal {
        app.log(Level::Warn, format!("calibration not started: {why}"));
        return Vec::new();
    }
    let c = &app.config.calibration;
    let views = (c.views + c.held_out_views) as usize;
    app.prompt = Some(Prompt::Calibrate { views });
    Vec::new()
}

/// `y` to the question: the sort thread sets it up; nothing moves before the first step.
pub fn answer_start(app: &mut App, yes: bool) -> Vec<Effect> {
    if !yes {
        app.log(Level::Info, "calibration cancelled: nothing moved");
        return Vec::new();
    }
    let c = &app.config.calibration;
    app.calibration = Some(CalibrationView {
        active: true,
        state: "waiting for a step".into(),
        total: (c.views + c.held_out_views) as usize,
        views: Vec::new(),
        fit: None,
    });
    app.calibrated = None;
    app.tab = Tab::Calibration;
    let key = |a| app.keymap.key_for(a);
    let text = format!(
        "calibration: {} one view, {} run, {} soft stop, {} abort",
        key(KeyAction::Sort(SortKey::Step)),
        key(KeyAction::Sort(SortKey::Run)),
        key(KeyAction::SoftStop),
        key(KeyAction::CalibrateAbort),
    );
    app.log(Level::Info, text);
    vec![Effect::Calibrate(CalibrateCommand::Start {
        config: Box::new(app.config.clone()),
        pose: app.pose,
    })]
}

/// A key while the calibration owns the arm: the sort keys drive it, the abort key ends it,
/// and every other key that would move the arm (or change its model) is refused. `None`: the
/// key does what it always does (help, the soft stop, the log, the tabs, ...).
pub fn while_calibrating(app: &mut App, action: KeyAction) -> Option<Vec<Effect>> {
    let key = match action {
        KeyAction::Sort(key) => key,
        KeyAction::CalibrateAbort => SortKey::Abort,
        KeyAction::Calibrate => {
            app.log(Level::Info, "a calibration is under way");
            return Some(Vec::new());
        }
        KeyAction::Minus
        | KeyAction::Plus
        | KeyAction::Cartesian(..)
        | KeyAction::Gripper
        | KeyAction::Home
        | KeyAction::Survey
        | KeyAction::TuneOffsets
        | KeyAction::SaveOffsets
        | KeyAction::Register
        | KeyAction::Connect => {
            let abort = app.keymap.key_for(KeyAction::CalibrateAbort);
            app.log(
                Level::Warn,
                format!("the calibration owns the arm: not now ({abort} aborts it)"),
            );
            return Some(Vec::new());
        }
        _ => return None,
    };
    if matches!(key, SortKey::Step | SortKey::Run) && app.stop_latched {
        let release = app.keymap.key_for(KeyAction::SoftStop);
        app.log(
            Level::Warn,
            format!("calibration: the soft stop is latched ({release} releases it); nothing sent"),
        );
        return Some(Vec::new());
    }
    Some(vec![Effect::Calibrate(CalibrateCommand::Key(key))])
}

/// The calibration finished: its report in the Log; a fit that may be written goes on to
/// the diff (and `y`), a poor one is named and dropped.
pub fn finished(app: &mut App, done: CalibrationDone) -> Vec<Effect> {
    for (level, line) in &done.lines {
        app.log(*level, line.clone());
    }
    if !done.refusals.is_empty() {
        app.log(
            Level::Warn,
            format!(
                "the calibration is not written: {}",
                done.refusals.join("; ")
            ),
        );
        return Vec::new();
    }
    let edits = done.edits.clone();
    app.calibrated = Some(Box::new(done));
    vec![Effect::PrepareCalibrationSave(edits)]
}

/// `y` (or not) to the diff.
pub fn answer_save(app: &mut App, yes: bool) -> Vec<Effect> {
    match (&app.calibrated, yes) {
        (Some(done), true) => vec![Effect::SaveCalibration(done.edits.clone())],
        _ => {
            app.calibrated = None;
            app.log(
                Level::Info,
                "calibration not written: the config is unchanged",
            );
            Vec::new()
        }
    }
}

/// The write happened (the backup's path) or failed. Written, the console takes the new
/// values as after an offset save: the config in force, the saved offsets, the arm model,
/// and (through `Retune`) the bus's gate and the sort run's planner.
pub fn saved(app: &mut App, result: Result<String, String>) -> Vec<Effect> {
    let done = app.calibrated.take();
    match (result, done) {
        (Ok(backup), Some(done)) => {
            let mut config = *done.config;
            // The gripper is no part of the fit: its offset as tuned now stays.
            config.joints.get_mut(Joint::Gripper).offset_deg = app.offset_deg(Joint::Gripper);
            app.config = config;
            for joint in Joint::ARM {
                let deg = app.config.joints.get(joint).offset_deg;
                if let Some(saved) = of_mut(&mut app.saved_offsets_deg, joint) {
                    *saved = deg;
                }
            }
            app.arm = Arm::from_config(&app.config);
            if let Some(pose) = app.pose {
                app.commanded_deg = app.joints_from_pose(&pose);
            }
            app.log(
                Level::Info,
                format!(
                    "calibration written to {} (previous file kept as {backup}); the arm \
                     moves with the new values from the next move",
                    app.config_path.display()
                ),
            );
            vec![Effect::Retune]
        }
        (Ok(_), None) => Vec::new(),
        (Err(e), _) => {
            app.log(
                Level::Error,
                format!("calibration write failed, nothing written: {e}"),
            );
            Vec::new()
        }
    }
}
