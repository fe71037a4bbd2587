//! The console's state: everything the panels show, owned by the main thread, changed only by
//! [`super::update::update`].

use super::engine::EngineView;
use super::keymap::KeyMap;
use super::log::{Level, Log};
use super::save_diff::DiffLine;
use crate::config::Config;
use crate::joint::{ArmJointsDeg, Joint};
use crate::kinematics::{Arm, IkSolution, ToolPose};
use crate::servo::{MoveId, ServoDeg, Target};
use std::path::PathBuf;

/// Which arm the console drives.
#[derive(Debug, Clone, PartialEq)]
pub enum BackendKind {
    /// The built-in simulator at this time scale (wall s per simulated s).
    Sim { time_scale: f64 },
    /// A real arm on this serial port.
    Serial { port: String },
}

/// The servo bus as the console last heard of it.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkStatus {
    /// A real arm's port is not open yet (the operator has not said yes).
    NotConnected,
    /// The bus thread is waiting for the banner and the first `GET`.
    Connecting,
    Ready,
    /// A move is running: `done` of `of` segments.
    Moving {
        id: MoveId,
        done: usize,
        of: usize,
    },
    /// A fault left the pose unknown; nothing is sent until the bus is resumed.
    Halted {
        reason: String,
    },
    /// The bus thread ended.
    Closed,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// ←/→ jog the selected joint.
    Jog,
    /// ←/→ change the selected joint's offset; the arm re-moves to the same joint angles.
    Tune,
}

/// Panels that share the screen's lower part on a small terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tab {
    Log,
    Ik,
    Map,
    Detections,
    /// What the camera sees now, between the sort run's looks.
    Live,
    /// The arm's calibration, view by view (listed only once one was started).
    Calibration,
}

impl Tab {
    pub const ALL: [Tab; 5] = [Tab::Log, Tab::Ik, Tab::Map, Tab::Detections, Tab::Live];

    pub fn title(self) -> &'static str {
        match self {
            Tab::Log => "Log",
            Tab::Ik => "IK",
            Tab::Map => "Map",
            Tab::Detections => "Detections",
            Tab::Live => "Live",
            Tab::Calibration => "Calib",
        }
    }

    /// The tabs listed: [`Tab::ALL`], and the calibration's once there is one.
    pub fn listed(calibration: bool) -> Vec<Tab> {
        let mut tabs = Tab::ALL.to_vec();
        if calibration {
            tabs.push(Tab::Calibration);
        }
        tabs
    }

    pub fn next(self, calibration: bool) -> Tab {
        let tabs = Tab::listed(calibration);
        let i = tabs.iter().position(|t| *t == self).unwrap_or(0);
        tabs.get(i + 1).copied().unwrap_or(Tab::Log)
    }
}

/// A question the operator answers with `y` (anything else declines).
#[derive(Debug, Clone, PartialEq)]
pub enum Prompt {
    Quit {
        reason: String,
    },
    Save {
        offsets: Vec<(Joint, f64)>,
        diff: Vec<DiffLine>,
    },
    Connect {
        port: String,
    },
    /// Start the arm's calibration: it moves through `views` views.
    Calibrate {
        views: usize,
    },
    /// Write the calibration: the lines it changes.
    SaveCalibration {
        diff: Vec<DiffLine>,
    },
}

/// Where the simulated arm truly is, for the map's overlay (never for decisions).
#[derive(Debug, Clone, PartialEq)]
pub struct TruthView {
    pub joints_deg: ArmJointsDeg,
    pub tool_mm: [f64; 3],
    /// Cubes on the table: colour and robot-frame x, y, mm.
    pub cubes: Vec<(String, [f64; 2])>,
}

/// The IK table's subject: a Cartesian target and every candidate for it.
#[derive(Debug, Clone, PartialEq)]
pub struct IkView {
    /// What asked for it (`tool x+ 5 mm`).
    pub label: String,
    pub solution: IkSolution,
}

/// How late a stop lands, for the status line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopLatency {
    /// Measured on our firmware: request to the `STOPPED` reply, ms.
    Measured(u64),
    /// The original firmware's bound for the last plan (its longest segment), ms.
    AtMost(u64),
}

pub struct App {
    /// The config in force, with the offsets as tuned now.
    pub config: Config,
    pub config_path: PathBuf,
    /// The offsets in the config file, per joint in [`Joint::ALL`] order, deg.
    pub saved_offsets_deg: [f64; 6],
    pub arm: Arm,
    pub keymap: KeyMap,
    pub backend: BackendKind,
    pub link: LinkStatus,
    /// The servo angles the firmware last reported, per channel.
    pub pose: Option<ServoDeg>,
    /// The joint angles the operator asked for (q1..q5, then the gripper), deg.
    pub commanded_deg: [f64; 6],
    pub selected: Joint,
    pub mode: Mode,
    pub jog_step: usize,
    pub offset_step: usize,
    pub time_scale_index: usize,
    pub stop_latched: bool,
    /// What the camera sees now, between the sort run's looks.
    pub live: Option<super::live_detect::LiveDetections>,
    /// The last live-detection failure logged (each kind once).
    pub live_error: Option<String>,
    /// The last registration held against the model (the tuning gauge).
    pub gauge: Option<super::gauge::GaugeShown>,
    /// The arm's calibration, once one was started (the last one stays shown).
    pub calibration: Option<super::calibration::CalibrationView>,
    /// A finished calibration that may be written (until it is, or declined).
    pub calibrated: Option<Box<super::calibration::CalibrationDone>>,
    pub prompt: Option<Prompt>,
    pub help: bool,
    pub log: Log,
    pub ik: Option<IkView>,
    pub truth: Option<TruthView>,
    pub engine: EngineView,
    pub recording: bool,
    pub tab: Tab,
    pub camera_fps: Option<f64>,
    /// The last move sent and not yet ended.
    pub in_flight: Option<MoveId>,
    /// Which firmware answered on connect (`original`, `visarm 0.1.0`).
    pub firmware: Option<String>,
    /// How late a stop lands: on our firmware the last one measured (request to `STOPPED`),
    /// on the original the last plan's bound (its longest segment), ms.
    pub stop_latency: Option<StopLatency>,
    pub next_move_id: MoveId,
    /// Wall clock of the event being handled, ms since the epoch.
    pub now_ms: u64,
    pub quit: bool,
}

impl App {
    /// Whether the bus said our firmware answered (timed moves, `STOP`).
    pub fn on_our_firmware(&self) -> bool {
        self.firmware
            .as_deref()
            .is_some_and(|f| f.starts_with("visarm"))
    }

    pub fn new(config: Config, config_path: PathBuf, backend: BackendKind, now_ms: u64) -> App {
        let offsets = Joint::ALL.map(|j| config.joints.get(j).offset_deg);
        let mut commanded_deg = [0.0; 6];
        commanded_deg[..5].copy_from_slice(&config.poses.home_deg);
        commanded_deg[5] = config.gripper.open_deg;
        let time_scale_index = match &backend {
            BackendKind::Sim { time_scale } => config
                .console
                .time_scales
                .iter()
                .position(|s| (s - time_scale).abs() < 1e-9)
                .unwrap_or(0),
            BackendKind::Serial { .. } => 0,
        };
        let link = match backend {
            BackendKind::Sim { .. } => LinkStatus::Connecting,
            BackendKind::Serial { .. } => LinkStatus::NotConnected,
        };
        let jog_step = config
            .console
            .jog_steps_deg
            .iter()
            .position(|s| *s >= 1.0)
            .unwrap_or(0);
        App {
            arm: Arm::from_config(&config),
            keymap: KeyMap::from_config(&config.console),
            log: Log::new(config.console.log_entries),
            saved_offsets_deg: offsets,
            config,
            config_path,
            backend,
            link,
            pose: None,
            commanded_deg,
            selected: Joint::Base,
            mode: Mode::Jog,
            jog_step,
            offset_step: 0,
            time_scale_index,
            stop_latched: false,
            live: None,
            live_error: None,
            gauge: None,
            calibration: None,
            calibrated: None,
            prompt: None,
            help: false,
            ik: None,
            truth: None,
            engine: EngineView::unavailable(),
            recording: false,
            tab: Tab::Log,
            camera_fps: None,
            in_flight: None,
            firmware: None,
            stop_latency: None,
            next_move_id: 1,
            now_ms,
            quit: false,
        }
    }

    pub fn log(&mut self, level: Level, text: impl Into<String>) {
        self.log.push(self.now_ms, level, text);
    }

    pub fn offset_deg(&self, joint: Joint) -> f64 {
        self.config.joints.get(joint).offset_deg
    }

    pub fn offsets_deg(&self) -> [f64; 6] {
        Joint::ALL.map(|j| self.offset_deg(j))
    }

    /// Offsets that differ from the file.
    pub fn unsaved_offsets(&self) -> Vec<(Joint, f64)> {
        Joint::ALL
            .into_iter()
            .filter(|j| (self.offset_deg(*j) - of(&self.saved_offsets_deg, *j)).abs() > 1e-9)
            .map(|j| (j, self.offset_deg(j)))
            .collect()
    }

    pub fn has_unsaved(&self) -> bool {
        !self.unsaved_offsets().is_empty()
    }

    /// A calibration is under way: it owns the arm.
    pub fn calibrating(&self) -> bool {
        self.calibration.as_ref().is_some_and(|c| c.active)
    }

    /// A move is running or on its way to the bus.
    pub fn is_moving(&self) -> bool {
        matches!(self.link, LinkStatus::Moving { .. }) || self.in_flight.is_some()
    }

    pub fn jog_step_deg(&self) -> f64 {
        pick(&self.config.console.jog_steps_deg, self.jog_step)
    }

    pub fn cartesian_step_mm(&self) -> f64 {
        pick(&self.config.console.cartesian_steps_mm, self.jog_step)
    }

    pub fn offset_step_deg(&self) -> f64 {
        pick(&self.config.console.offset_steps_deg, self.offset_step)
    }

    /// The servo angle a joint angle gives with the offsets as tuned now (unrounded), deg.
    pub fn servo_for(&self, joint: Joint, joint_deg: f64) -> f64 {
        self.config.joints.get(joint).servo_from_joint(joint_deg)
    }

    /// The joint angles (q1..q5, gripper) the firmware's servo angles stand for now, deg.
    pub fn joints_from_pose(&self, pose: &ServoDeg) -> [f64; 6] {
        Joint::ALL.map(|joint| {
            let j = self.config.joints.get(joint);
            let servo = pose
                .get(usize::from(j.channel))
                .copied()
                .map_or(0.0, f64::from);
            j.joint_from_servo(servo)
        })
    }

    /// The servo angle last reported for a joint's channel.
    pub fn servo_reported(&self, joint: Joint) -> Option<i32> {
        let channel = usize::from(self.config.joints.get(joint).channel);
        self.pose.and_then(|p| p.get(channel).copied())
    }

    /// The target for the bus (q1..q5, then the gripper); the bus's gate has the tuned
    /// offsets (every offset change sends it the new ones first).
    pub fn bus_target(&self, q: &[f64; 6]) -> Target {
        let mut joints_deg = [0.0; 5];
        joints_deg.copy_from_slice(&q[..5]);
        Target {
            joints_deg,
            gripper_deg: Some(of(q, Joint::Gripper)),
        }
    }

    pub fn arm_joints(&self) -> ArmJointsDeg {
        let mut q = [0.0; 5];
        q.copy_from_slice(&self.commanded_deg[..5]);
        q
    }

    /// FK of the commanded joints.
    pub fn tool(&self) -> ToolPose {
        self.arm.chain.tool(&self.arm_joints())
    }

    pub fn time_scale(&self) -> Option<f64> {
        match self.backend {
            BackendKind::Sim { time_scale } => Some(time_scale),
            BackendKind::Serial { .. } => None,
        }
    }
}

/// A joint's entry of a per-joint array ([`Joint::ALL`] order). Every joint has one; NaN
/// would only reach the gate, which refuses it.
pub fn of(values: &[f64; 6], joint: Joint) -> f64 {
    values.get(joint.index()).copied().unwrap_or(f64::NAN)
}

pub fn of_mut(values: &mut [f64; 6], joint: Joint) -> Option<&mut f64> {
    values.get_mut(joint.index())
}

fn pick(list: &[f64], index: usize) -> f64 {
    list.get(index)
        .or_else(|| list.last())
        .copied()
        .unwrap_or(1.0)
}
