//! A sort run driven by events, for the console: the engine's actions become bus commands
//! (through the bus thread, so the UI never waits on the firmware), waits run on the rig's
//! clock, and a look takes the first camera frame from after the arm settled. One step at a
//! time (`step`), or continuously (`run`); `pause` and `abort` take effect at the next step
//! boundary. A soft stop of the arm pauses the run; the interrupted (or held) move is sent
//! again on the next step. A bus that halts (the pose unknown) faults the run; once the bus
//! is resumed ([`LiveRun::resume`]) the next step surveys again.

use super::action::{Action, Outcome};
use super::cubes::CubeRecord;
use super::engine::{Engine, EngineState, LogLine};
use super::interpret::{self, MoveResult};
use super::observe::Perception;
use crate::camera::Frame;
use crate::joint::ArmJointsDeg;
use crate::servo::{BusCommand, BusEvent, MoveId, Target};

/// Move ids of the run: far above the ones an operator's jogs use, so that the two never mix.
pub const FIRST_MOVE_ID: MoveId = 1 << 48;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunMode {
    /// One action per step.
    Stepping,
    /// Actions follow each other.
    Running,
    /// The action in flight finishes; nothing new starts.
    Paused,
}

/// What the run waits for.
#[derive(Debug, Clone, PartialEq)]
enum Pending {
    Nothing,
    Move {
        id: MoveId,
        joints_deg: ArmJointsDeg,
    },
    Wait {
        until_ms: u64,
    },
    /// A frame taken at or after `after_ms` (rig clock).
    Frame {
        after_ms: u64,
    },
}

/// What the operator asks of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunCommand {
    Step,
    Run,
    Pause,
    Abort,
}

pub struct LiveRun {
    engine: Engine,
    eyes: Box<dyn Perception + Send>,
    mode: RunMode,
    pending: Pending,
    next_id: MoveId,
    commanded: ArmJointsDeg,
    log: Vec<LogLine>,
    /// Actions carried out and what they gave, since the last [`LiveRun::take_steps`].
    steps: Vec<(String, String)>,
    /// Rig clock when the run first started an action, for the summary, ms.
    started_ms: Option<u64>,
}

impl LiveRun {
    /// A run that starts with the arm at `pose_deg`, gripper at `gripper_deg`.
    pub fn new(
        mut engine: Engine,
        eyes: Box<dyn Perception + Send>,
        pose_deg: ArmJointsDeg,
        gripper_deg: f64,
    ) -> LiveRun {
        engine.set_pose(pose_deg, gripper_deg);
        LiveRun {
            engine,
            eyes,
            mode: RunMode::Paused,
            pending: Pending::Nothing,
            next_id: FIRST_MOVE_ID,
            commanded: pose_deg,
            log: Vec::new(),
            steps: Vec::new(),
            started_ms: None,
        }
    }

    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// The empty-board registration on `frame`, taken at `joints_deg` (see
    /// [`Perception::register_empty`]).
    pub fn register_empty(
        &mut self,
        frame: &Frame,
        joints_deg: &ArmJointsDeg,
    ) -> Result<String, super::failure::LookError> {
        self.eyes.register_empty(frame, joints_deg)
    }

    /// The operator tuned the offsets (see [`Engine::retune`]).
    pub fn retune(&mut self, config: &crate::config::Config) {
        self.engine.retune(config);
    }

    pub fn mode(&self) -> RunMode {
        self.mode
    }

    /// Whether an action is in flight.
    pub fn busy(&self) -> bool {
        self.pending != Pending::Nothing
    }

    /// Whether the run pauses for a time of its own (a settle, the gripper's relax): it ends
    /// on the clock, which the caller should read often then.
    pub fn waiting(&self) -> bool {
        matches!(self.pending, Pending::Wait { .. })
    }

    /// Whether the run waits for a camera frame (a look, a visual-servo look or a grasp check
    /// is pending).
    pub fn looking(&self) -> bool {
        matches!(self.pending, Pending::Frame { .. })
    }

    /// The action the next step carries out (or the one in flight).
    pub fn next_action(&self) -> Option<&Action> {
        self.engine.next()
    }

    pub fn cubes(&self) -> &[CubeRecord] {
        self.engine.cubes().all()
    }

    /// Engine log lines since the last call.
    pub fn take_log(&mut self) -> Vec<LogLine> {
        let mut lines = std::mem::take(&mut self.log);
        lines.extend(self.engine.take_log());
        lines
    }

    /// Actions carried out since the last call, each with what it gave (for recordings).
    pub fn take_steps(&mut self) -> Vec<(String, String)> {
        std::mem::take(&mut self.steps)
    }

    /// The frame the last look used, the joints it was taken at, and its detections, once.
    pub fn take_frame(&mut self) -> Option<(Frame, ArmJointsDeg, Vec<crate::vision::Detection>)> {
        let (frame, detections) = self.eyes.take_last_frame()?;
        Some((frame, self.commanded, detections))
    }

    /// The board pose the last look or registration found in its own frame, once.
    pub fn take_board_pose(&mut self) -> Option<crate::vision::geometry::BoardPose> {
        self.eyes.take_board_pose()
    }

    /// A short state for the status line.
    pub fn state_label(&self) -> String {
        match self.engine.state() {
            EngineState::Running => match (self.mode, self.busy()) {
                (RunMode::Running, _) => "running".into(),
                (_, true) => "stepping".into(),
                (RunMode::Paused, false) => "paused".into(),
                (RunMode::Stepping, false) => "waiting for a step".into(),
            },
            EngineState::Faulted(why) => format!("fault: {why}"),
            EngineState::Finished => "finished".into(),
            EngineState::Aborted => "aborted".into(),
        }
    }

    /// The operator's command; the bus commands to send.
    pub fn command(&mut self, command: RunCommand, now_ms: u64) -> Vec<BusCommand> {
        match command {
            RunCommand::Step => {
                self.mode = RunMode::Stepping;
                self.start_next(now_ms)
            }
            RunCommand::Run => {
                self.mode = RunMode::Running;
                self.start_next(now_ms)
            }
            RunCommand::Pause => {
                self.mode = RunMode::Paused;
                Vec::new()
            }
            RunCommand::Abort => {
                self.mode = RunMode::Paused;
                self.engine.abort();
                Vec::new()
            }
        }
    }

    /// Whether the run is faulted and waits for the bus to be resumed.
    pub fn faulted(&self) -> bool {
        matches!(self.engine.state(), EngineState::Faulted(_))
    }

    /// Leaves a fault: the pose comes from the bus again (after it was resumed). Nothing is
    /// sent now; the next step (or run) surveys again.
    pub fn resume(&mut self, pose_deg: ArmJointsDeg, gripper_deg: f64) {
        if !self.faulted() {
            return;
        }
        self.pending = Pending::Nothing;
        self.commanded = pose_deg;
        self.mode = RunMode::Paused;
        self.engine.resume(pose_deg, gripper_deg);
        self.say("the bus was resumed: the next step surveys the board again");
    }

    /// A bus event: the run's own moves, and a bus that halted under it.
    pub fn on_bus_event(&mut self, event: &BusEvent, now_ms: u64) -> Vec<BusCommand> {
        // The bus said who answered on connect: plan for that firmware.
        if let BusEvent::Firmware { id } = event {
            self.engine.plan_for(id);
        }
        let pending_move = match &self.pending {
            Pending::Move { id, .. } => Some(*id),
            _ => None,
        };
        // A halt that is not the run's own move's (a reset while it waited or looked): the
        // arm may have jumped and the jaws opened; nothing the run believes holds any more.
        if let BusEvent::Fault {
            id,
            error,
            pose_known: false,
        } = event
            && (id.is_none() || *id != pending_move)
            && *self.engine.state() == EngineState::Running
            && self.started_ms.is_some()
        {
            self.pending = Pending::Nothing;
            self.mode = RunMode::Paused;
            self.engine.halt(error.clone());
            return Vec::new();
        }
        let Pending::Move { id, joints_deg } = self.pending.clone() else {
            return Vec::new();
        };
        let outcome = match event {
            BusEvent::MoveDone { id: done, .. } if *done == id => {
                self.commanded = joints_deg;
                interpret::moved(MoveResult::Done)
            }
            // Stopped by the operator, or replaced by a jog: pause; the same move goes out
            // again on the next step.
            BusEvent::Stopped { id: s, .. } | BusEvent::Superseded { id: s } if *s == id => {
                self.pending = Pending::Nothing;
                self.mode = RunMode::Paused;
                self.say("the run's move was interrupted: paused (the next step sends it again)");
                return Vec::new();
            }
            BusEvent::Held { id: h } if *h == id => {
                self.pending = Pending::Nothing;
                self.mode = RunMode::Paused;
                self.say(
                    "the soft stop is latched: the run's move was held, nothing sent; paused \
                     (after the release the next step sends it)",
                );
                return Vec::new();
            }
            BusEvent::Refused { id: r, refusal } if *r == id => {
                interpret::moved(MoveResult::Refused {
                    refusal: refusal.clone(),
                    pose_known: true,
                })
            }
            BusEvent::Fault {
                id: Some(f),
                error,
                pose_known,
            } if *f == id => interpret::moved(MoveResult::Failed {
                error: error.clone(),
                pose_known: *pose_known,
            }),
            _ => return Vec::new(),
        };
        self.finish_action(outcome, now_ms)
    }

    /// A camera frame: a pending look takes the first one taken after the arm settled.
    pub fn on_frame(&mut self, frame: &Frame, now_ms: u64) -> Vec<BusCommand> {
        let Pending::Frame { after_ms } = self.pending else {
            return Vec::new();
        };
        if frame.timestamp_ms < after_ms {
            return Vec::new();
        }
        let outcome = match self.engine.next() {
            Some(Action::Look) => interpret::looked(self.eyes.as_mut(), Ok(frame), &self.commanded),
            Some(Action::CheckGrasp { expected, .. }) => {
                let expected = expected.clone();
                interpret::checked(self.eyes.as_mut(), Ok(frame), &self.commanded, &expected)
            }
            Some(Action::Align { expected, .. }) => {
                let expected = expected.clone();
                interpret::aligned(self.eyes.as_mut(), Ok(frame), &expected)
            }
            _ => return Vec::new(),
        };
        self.finish_action(outcome, now_ms)
    }

    /// The rig's clock moved: a pending wait may be over.
    pub fn tick(&mut self, now_ms: u64) -> Vec<BusCommand> {
        match self.pending {
            Pending::Wait { until_ms } if now_ms >= until_ms => {
                self.finish_action(Outcome::Waited, now_ms)
            }
            _ => Vec::new(),
        }
    }

    fn finish_action(&mut self, outcome: Outcome, now_ms: u64) -> Vec<BusCommand> {
        self.pending = Pending::Nothing;
        if let Some(action) = self.engine.next() {
            self.steps.push((action.to_string(), outcome.to_string()));
        }
        self.engine.feed(outcome);
        if *self.engine.state() == EngineState::Finished {
            self.summarise(now_ms);
        }
        if self.mode == RunMode::Running {
            self.start_next(now_ms)
        } else {
            Vec::new()
        }
    }

    /// One line when the run ends: what was sorted, the attempts, the rig time it took.
    fn summarise(&mut self, now_ms: u64) {
        let cubes = self.engine.cubes().all();
        let placed = cubes
            .iter()
            .filter(|c| c.status == super::cubes::CubeStatus::Placed)
            .count();
        let attempts: u32 = cubes.iter().map(|c| c.attempts).sum();
        let seconds = now_ms.saturating_sub(self.started_ms.unwrap_or(now_ms)) as f64 / 1000.0;
        let text = format!(
            "run finished: {placed} of {} cube(s) sorted, {attempts} pick attempt(s), {seconds:.1} s",
            cubes.len()
        );
        self.say(&text);
    }

    /// Starts the engine's next action unless one is in flight.
    fn start_next(&mut self, now_ms: u64) -> Vec<BusCommand> {
        if self.busy() {
            return Vec::new();
        }
        if *self.engine.state() == EngineState::Running && self.started_ms.is_none() {
            self.started_ms = Some(now_ms);
        }
        let Some(action) = self.engine.next().cloned() else {
            return Vec::new();
        };
        match action {
            Action::Move {
                joints_deg,
                gripper_deg,
                ..
            } => {
                let id = self.next_id;
                self.next_id += 1;
                self.pending = Pending::Move { id, joints_deg };
                vec![BusCommand::Move {
                    id,
                    target: Target {
                        joints_deg,
                        gripper_deg: Some(gripper_deg),
                    },
                }]
            }
            Action::Wait { ms } => {
                self.pending = Pending::Wait {
                    until_ms: now_ms + ms,
                };
                Vec::new()
            }
            Action::Look | Action::CheckGrasp { .. } | Action::Align { .. } => {
                self.pending = Pending::Frame { after_ms: now_ms };
                Vec::new()
            }
            Action::Finish => {
                self.engine.feed(Outcome::Waited);
                if *self.engine.state() == EngineState::Finished {
                    self.summarise(now_ms);
                }
                Vec::new()
            }
        }
    }

    fn say(&mut self, text: &str) {
        self.log.push(LogLine {
            kind: super::engine::LogKind::Info,
            text: text.to_string(),
        });
    }
}
