//! The calibration attached to the console, on the sort thread: the session's actions
//! (`crate::calibrate_arm::Session`, the same one `visarm calibrate-arm` drives) become bus
//! commands through the bus thread (its gate and its one soft-stop latch), its waits run on
//! the rig's clock, its looks take the first camera frame from after the arm settled and
//! register it here, off the UI thread. One view per step, or a run; a pause (the soft stop)
//! takes effect at the next action, and an interrupted or held move goes out again on the
//! next step.

use super::action::SortKey;
use super::calibration::{CalibrationDone, CalibrationView};
use super::log::Level;
use crate::calibrate_arm::{self as cal, Action, Looker, Reply, Session};
use crate::camera::Frame;
use crate::camera::feed::Clock;
use crate::config::Config;
use crate::servo::{BusCommand, BusEvent, MoveId, ServoDeg};

/// Move ids of the calibration: above the sort run's ([`crate::sort::live::FIRST_MOVE_ID`]),
/// so that neither takes the other's events for its own.
pub const FIRST_MOVE_ID: MoveId = 1 << 49;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// One view per step.
    Stepping,
    Running,
    Paused,
}

/// What the calibration waits for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pending {
    Nothing,
    Move(MoveId),
    Wait {
        until_ms: u64,
    },
    /// A frame taken at or after this (rig clock, ms).
    Frame {
        after_ms: u64,
    },
}

pub struct CalibrationRun {
    session: Session,
    looker: Looker,
    config: Config,
    clock: Clock,
    mode: Mode,
    pending: Pending,
    next_id: MoveId,
    started_ms: Option<u64>,
    /// Why it ended early (failed, aborted).
    ended: Option<String>,
    done: Option<CalibrationDone>,
    log: Vec<(Level, String)>,
    shown: Option<CalibrationView>,
}

impl CalibrationRun {
    /// A calibration with `config`, the arm standing at `pose`, on the rig's clock; nothing
    /// moves before the first step.
    pub fn new(
        config: &Config,
        pose: Option<&ServoDeg>,
        clock: Clock,
    ) -> Result<CalibrationRun, String> {
        let looker = Looker::new(config).map_err(|e| e.to_string())?;
        Ok(CalibrationRun {
            session: Session::new(config, pose),
            looker,
            config: config.clone(),
            clock,
            mode: Mode::Paused,
            pending: Pending::Nothing,
            next_id: FIRST_MOVE_ID,
            started_ms: None,
            ended: None,
            done: None,
            log: Vec::new(),
            shown: None,
        })
    }

    /// Whether it still runs (not finished, failed or aborted).
    pub fn active(&self) -> bool {
        self.ended.is_none() && !self.session.finished()
    }

    /// Whether it pauses at a view (the settle, the gap between frames): that ends on the clock.
    pub fn waiting(&self) -> bool {
        matches!(self.pending, Pending::Wait { .. })
    }

    /// Whether it waits for the next frame.
    pub fn looking(&self) -> bool {
        matches!(self.pending, Pending::Frame { .. })
    }

    pub fn command(&mut self, key: SortKey) -> Vec<BusCommand> {
        if !self.active() {
            return Vec::new();
        }
        match key {
            SortKey::Step | SortKey::Run => {
                self.mode = if key == SortKey::Step {
                    Mode::Stepping
                } else {
                    Mode::Running
                };
                self.start_next()
            }
            SortKey::Pause => {
                self.mode = Mode::Paused;
                Vec::new()
            }
            SortKey::Abort => {
                self.mode = Mode::Paused;
                self.end(
                    Level::Warn,
                    "calibration aborted: nothing written; the arm stays where it is".into(),
                );
                Vec::new()
            }
        }
    }

    pub fn on_bus(&mut self, event: &BusEvent) -> Vec<BusCommand> {
        let Pending::Move(id) = self.pending else {
            // A halt while it waited or looked: the arm may have jumped.
            if let BusEvent::Fault {
                error,
                pose_known: false,
                ..
            } = event
                && self.active()
                && self.started_ms.is_some()
            {
                self.pending = Pending::Nothing;
                self.end(
                    Level::Error,
                    format!("calibration failed: the bus halted ({error}); nothing written"),
                );
            }
            return Vec::new();
        };
        match event {
            BusEvent::MoveDone { id: done, pose } if *done == id => {
                self.session.feed(Reply::Moved(*pose));
                self.advance()
            }
            BusEvent::Stopped { id: s, .. }
            | BusEvent::Superseded { id: s }
            | BusEvent::Held { id: s }
                if *s == id =>
            {
                self.pending = Pending::Nothing;
                self.mode = Mode::Paused;
                self.say(
                    Level::Warn,
                    "calibration paused: its move was stopped or held (the next step sends it again)",
                );
                Vec::new()
            }
            BusEvent::Refused { id: r, refusal } if *r == id => {
                self.pending = Pending::Nothing;
                self.end(
                    Level::Error,
                    format!("calibration failed: a view's move was refused: {refusal}"),
                );
                Vec::new()
            }
            BusEvent::Fault {
                id: Some(f), error, ..
            } if *f == id => {
                self.pending = Pending::Nothing;
                self.end(
                    Level::Error,
                    format!("calibration failed: bus fault on a view's move: {error}"),
                );
                Vec::new()
            }
            _ => Vec::new(),
        }
    }

    /// A camera frame: a pending look registers the first one taken after the arm settled.
    pub fn on_frame(&mut self, frame: &Frame) -> Vec<BusCommand> {
        let Pending::Frame { after_ms } = self.pending else {
            return Vec::new();
        };
        if frame.timestamp_ms < after_ms {
            return Vec::new();
        }
        let Some(Action::Look(look)) = self.session.next() else {
            return Vec::new();
        };
        match self.looker.look(&look, frame) {
            Ok(reply) => {
                self.session.feed(reply);
                self.advance()
            }
            Err(e) => {
                self.pending = Pending::Nothing;
                self.end(Level::Error, format!("calibration failed: vision: {e}"));
                Vec::new()
            }
        }
    }

    /// The rig's clock moved: a pending wait may be over.
    pub fn tick(&mut self) -> Vec<BusCommand> {
        match self.pending {
            Pending::Wait { until_ms } if (self.clock)() >= until_ms => {
                self.session.feed(Reply::Waited);
                self.advance()
            }
            _ => Vec::new(),
        }
    }

    /// Log lines since the last call.
    pub fn take_log(&mut self) -> Vec<(Level, String)> {
        std::mem::take(&mut self.log)
    }

    /// The result, once, when it finished.
    pub fn take_done(&mut self) -> Option<CalibrationDone> {
        self.done.take()
    }

    /// What the panel should show, when it changed.
    pub fn view(&mut self) -> Option<CalibrationView> {
        let view = CalibrationView {
            active: self.active(),
            state: self.state_label(),
            total: self.session.total_views(),
            views: self.session.records().to_vec(),
            fit: self
                .session
                .records()
                .iter()
                .rev()
                .find_map(|r| r.fit_after),
        };
        if self.shown.as_ref() == Some(&view) {
            return None;
        }
        self.shown = Some(view.clone());
        Some(view)
    }

    fn state_label(&self) -> String {
        if let Some(why) = &self.ended {
            return why.clone();
        }
        if self.session.finished() {
            return "finished".into();
        }
        let doing = match self.pending {
            Pending::Nothing => None,
            Pending::Move(_) => Some("moving"),
            Pending::Wait { .. } => Some("settling"),
            Pending::Frame { .. } => Some("looking"),
        };
        match (self.mode, doing) {
            (Mode::Running, Some(d)) => format!("running: {d}"),
            (Mode::Running, None) => "running".into(),
            (_, Some(d)) => format!("stepping: {d}"),
            (Mode::Paused, None) if self.started_ms.is_none() => "waiting for a step".into(),
            (Mode::Paused, None) => "paused".into(),
            (Mode::Stepping, None) => "waiting for a step".into(),
        }
    }

    /// The action after a reply: the next one, unless a step ends here (or it is over).
    fn advance(&mut self) -> Vec<BusCommand> {
        self.pending = Pending::Nothing;
        if let Some(f) = self.session.failure() {
            let text = format!("calibration failed: {f}; nothing written");
            self.end(Level::Error, text);
            return Vec::new();
        }
        if self.session.finished() {
            self.finish();
            return Vec::new();
        }
        let go_on = match self.mode {
            Mode::Running => true,
            Mode::Stepping => !self.session.between_views(),
            Mode::Paused => false,
        };
        if go_on { self.start_next() } else { Vec::new() }
    }

    fn start_next(&mut self) -> Vec<BusCommand> {
        if self.pending != Pending::Nothing || !self.active() {
            return Vec::new();
        }
        let now = (self.clock)();
        self.started_ms.get_or_insert(now);
        match self.session.next() {
            Some(Action::Move(target)) => {
                let id = self.next_id;
                self.next_id += 1;
                self.pending = Pending::Move(id);
                vec![BusCommand::Move { id, target }]
            }
            Some(Action::Wait(ms)) => {
                self.pending = Pending::Wait { until_ms: now + ms };
                Vec::new()
            }
            Some(Action::Look(_)) => {
                self.pending = Pending::Frame { after_ms: now };
                Vec::new()
            }
            None => Vec::new(),
        }
    }

    /// The session finished: the fit, its judgement and what a write would change.
    fn finish(&mut self) {
        let now = (self.clock)();
        let arm_s = now.saturating_sub(self.started_ms.unwrap_or(now)) as f64 / 1000.0;
        let measured = self.session.measured(arm_s);
        let outcome = cal::outcome(&self.config, &measured);
        let text = crate::cli::calibrate_arm_report::answer(
            &self.config,
            &measured,
            &outcome,
            None,
            false,
        )
        .unwrap_or_else(|e| e.to_string());
        let mut lines: Vec<(Level, String)> = vec![(Level::Info, "calibration finished:".into())];
        lines.extend(
            text.lines()
                .filter(|l| !l.starts_with("not written") && !l.starts_with("not writable"))
                .map(|l| (Level::Info, l.trim_end().to_string())),
        );
        for r in &outcome.refusals {
            lines.push((Level::Warn, format!("not writable: {r}")));
        }
        self.done = Some(CalibrationDone {
            lines,
            refusals: outcome.refusals.clone(),
            edits: outcome.edits(&self.config),
            config: Box::new(outcome.config(&self.config)),
        });
    }

    fn end(&mut self, level: Level, text: String) {
        self.say(level, &text);
        self.ended = Some(text);
    }

    fn say(&mut self, level: Level, text: &str) {
        self.log.push((level, text.to_string()));
    }
}
