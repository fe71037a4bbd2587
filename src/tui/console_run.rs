//! The sort engine attached to the console: the event-driven run ([`LiveRun`]) with the vision
//! pipeline as its eyes, fed the bus events, camera frames and clock ticks the loop already
//! receives; what it shows goes to the screen as an [`EngineView`].

use super::action::SortKey;
use super::engine::{DetectionRow, EngineView, NextIk, RowStatus};
use super::log::Level;
use crate::camera::Frame;
use crate::camera::feed::Clock;
use crate::config::Config;
use crate::servo::{BusCommand, BusEvent, Gate, ServoMap};
use crate::sort::eyes::VisionEyes;
use crate::sort::live::{LiveRun, RunCommand};
use crate::sort::{CubeStatus, Engine, LogKind, MotionStyle};

/// What a recording takes from the run between two looks at it.
pub struct Steps {
    pub done: Vec<(String, String)>,
    pub frame: Option<(
        Frame,
        crate::joint::ArmJointsDeg,
        Vec<crate::record::RecordedDetection>,
    )>,
}

impl Steps {
    /// Nothing (no sort engine attached).
    pub fn none() -> Steps {
        Steps {
            done: Vec::new(),
            frame: None,
        }
    }
}

pub struct ConsoleRun {
    run: LiveRun,
    clock: Clock,
    shown: Option<EngineView>,
    /// A registration asked for: the joints, and the clock time the frame must be newer than.
    register: Option<([f64; 5], u64)>,
    log: Vec<(Level, String)>,
    /// Servo to joint angles with the offsets in force (a resumed bus reports servo angles).
    map: ServoMap,
}

impl ConsoleRun {
    /// A run on the rig's clock (the simulator's, or the wall clock for a real arm; the
    /// camera's frames are stamped on the same one), from the pose the board boots into.
    pub fn new(config: &Config, clock: Clock) -> Result<ConsoleRun, String> {
        let eyes = VisionEyes::new(config).map_err(|e| e.to_string())?;
        let (pose, gripper) = Gate::from_config(config)
            .map()
            .joints_from_servos(&[0.0; 6]);
        let engine = Engine::new(config, MotionStyle::Planned, None);
        Ok(ConsoleRun {
            run: LiveRun::new(engine, Box::new(eyes), pose, gripper),
            clock,
            shown: None,
            register: None,
            log: Vec::new(),
            map: ServoMap::from_config(config),
        })
    }

    pub fn command(&mut self, key: SortKey) -> Vec<BusCommand> {
        let command = match key {
            SortKey::Step => RunCommand::Step,
            SortKey::Run => RunCommand::Run,
            SortKey::Pause => RunCommand::Pause,
            SortKey::Abort => RunCommand::Abort,
        };
        self.run.command(command, (self.clock)())
    }

    /// The operator tuned the offsets: the planner checks reach with them from now on.
    pub fn retune(&mut self, config: &Config) {
        self.map = ServoMap::from_config(config);
        self.run.retune(config);
    }

    pub fn on_bus(&mut self, event: &BusEvent) -> Vec<BusCommand> {
        // The bus read the pose back after a halt (`u`, or a reconnect): a faulted run takes
        // it and surveys again on the next step.
        if let BusEvent::Connected { angles, .. } = event
            && self.run.faulted()
        {
            let (pose, gripper) = self.map.joints_from_servos(angles);
            self.run.resume(pose, gripper);
        }
        self.run.on_bus_event(event, (self.clock)())
    }

    pub fn on_frame(&mut self, frame: &Frame) -> Vec<BusCommand> {
        if let Some((q, after_ms)) = self.register
            && frame.timestamp_ms >= after_ms
        {
            self.register = None;
            let entry = match self.run.register_empty(frame, &q) {
                Ok(found) => (Level::Info, found),
                Err(why) => (Level::Warn, format!("registration failed: {why}")),
            };
            self.log.push(entry);
        }
        self.run.on_frame(frame, (self.clock)())
    }

    /// Whether the run (or a registration) waits for the next frame.
    /// Whether the run pauses for a time of its own (it ends on the clock).
    pub fn waiting(&self) -> bool {
        self.run.waiting()
    }

    pub fn looking(&self) -> bool {
        self.register.is_some() || self.run.looking()
    }

    /// The rig's clock now, ms.
    pub fn now_ms(&self) -> u64 {
        (self.clock)()
    }

    /// Registers the empty board from the next frame, taken at `joints_deg`.
    pub fn request_register(&mut self, joints_deg: [f64; 5]) {
        self.register = Some((joints_deg, (self.clock)()));
    }

    pub fn tick(&mut self) -> Vec<BusCommand> {
        self.run.tick((self.clock)())
    }

    /// For a recording: the steps carried out since the last call, and the frame the last
    /// look used (with the joints it was taken at and its detections).
    pub fn take_record(&mut self) -> Steps {
        Steps {
            done: self.run.take_steps(),
            frame: self.run.take_frame(),
        }
    }

    /// The board pose the run's last look or registration found in its own frame, once.
    pub fn take_board_pose(&mut self) -> Option<crate::vision::geometry::BoardPose> {
        self.run.take_board_pose()
    }

    /// The engine's log since the last call (and the registrations' lines), with the
    /// console's levels; the sort thread hands them to `tracing` under the target `sort`.
    pub fn take_log(&mut self) -> Vec<(Level, String)> {
        let own = std::mem::take(&mut self.log);
        own.into_iter()
            .chain(self.run.take_log().into_iter().map(|l| {
                let level = match l.kind {
                    LogKind::Info | LogKind::Grasp => Level::Info,
                    LogKind::Retry | LogKind::Skip => Level::Warn,
                    LogKind::Fault => Level::Error,
                };
                (level, l.text)
            }))
            .collect()
    }

    /// What the screen should show, when it changed.
    pub fn view(&mut self) -> Option<EngineView> {
        let view = EngineView {
            available: true,
            state: self.run.state_label(),
            next_action: self.run.next_action().map(|a| a.to_string()),
            next_ik: match self.run.next_action() {
                Some(
                    a @ crate::sort::Action::Move {
                        tool_mm,
                        candidate: Some(choice),
                        ..
                    },
                ) => Some(NextIk {
                    label: format!("sort: {a}"),
                    tool_mm: *tool_mm,
                    choice: *choice,
                }),
                _ => None,
            },
            detections: self
                .run
                .cubes()
                .iter()
                .map(|r| DetectionRow {
                    color: r.last_seen.color.clone(),
                    pixel: r.last_seen.pixel,
                    robot_mm: Some(r.last_seen.top_mm),
                    area_px: r.last_seen.area_px,
                    yaw_deg: r.last_seen.yaw_deg,
                    status: match r.status {
                        CubeStatus::Queued | CubeStatus::Unseen => RowStatus::Queued,
                        CubeStatus::Picking => RowStatus::Picking,
                        CubeStatus::Verified => RowStatus::Verified,
                        CubeStatus::Placed => RowStatus::Placed,
                        CubeStatus::Skipped(_) | CubeStatus::Failed => RowStatus::Failed,
                    },
                })
                .collect(),
        };
        if self.shown.as_ref() == Some(&view) {
            return None;
        }
        self.shown = Some(view.clone());
        Some(view)
    }
}
