//! What a key means, before anything happens: the keymap turns key presses into these.

use crate::joint::Joint;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SortKey {
    Step,
    Run,
    Pause,
    Abort,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyAction {
    Help,
    Quit,
    /// Ctrl-C: stop at the next segment boundary and quit, no questions.
    Interrupt,
    SelectJoint(Joint),
    PreviousJoint,
    NextJoint,
    /// Jog the selected joint down one step (in tuning mode: its offset).
    Minus,
    Plus,
    SmallerStep,
    LargerStep,
    /// Cartesian jog of the tool point, robot frame, by one step in the sign's direction.
    Cartesian(Axis, i8),
    Gripper,
    Home,
    Survey,
    SoftStop,
    TuneOffsets,
    SaveOffsets,
    Sort(SortKey),
    /// Calibrate the arm (`visarm calibrate-arm` step by step; it asks first).
    Calibrate,
    /// Abort the calibration (the sort abort key does too).
    CalibrateAbort,
    Record,
    /// Empty-board registration from the next frame (at the survey pose).
    Register,
    TimeScale,
    ResumeBus,
    Connect,
    NextTab,
    LogOlder,
    LogNewer,
    LogLatest,
}

impl KeyAction {
    /// The action a config name stands for (`console.keys.<name>`).
    pub fn from_name(name: &str) -> Option<KeyAction> {
        let joint = |n: usize| Joint::ALL.get(n).copied().map(KeyAction::SelectJoint);
        Some(match name {
            "help" => KeyAction::Help,
            "quit" => KeyAction::Quit,
            "joint_1" => return joint(0),
            "joint_2" => return joint(1),
            "joint_3" => return joint(2),
            "joint_4" => return joint(3),
            "joint_5" => return joint(4),
            "joint_6" => return joint(5),
            "previous_joint" => KeyAction::PreviousJoint,
            "next_joint" => KeyAction::NextJoint,
            "minus" => KeyAction::Minus,
            "plus" => KeyAction::Plus,
            "smaller_step" => KeyAction::SmallerStep,
            "larger_step" => KeyAction::LargerStep,
            "x_plus" => KeyAction::Cartesian(Axis::X, 1),
            "x_minus" => KeyAction::Cartesian(Axis::X, -1),
            "y_plus" => KeyAction::Cartesian(Axis::Y, 1),
            "y_minus" => KeyAction::Cartesian(Axis::Y, -1),
            "z_plus" => KeyAction::Cartesian(Axis::Z, 1),
            "z_minus" => KeyAction::Cartesian(Axis::Z, -1),
            "gripper" => KeyAction::Gripper,
            "home" => KeyAction::Home,
            "survey" => KeyAction::Survey,
            "soft_stop" => KeyAction::SoftStop,
            "tune_offsets" => KeyAction::TuneOffsets,
            "save_offsets" => KeyAction::SaveOffsets,
            "sort_step" => KeyAction::Sort(SortKey::Step),
            "sort_run" => KeyAction::Sort(SortKey::Run),
            "sort_pause" => KeyAction::Sort(SortKey::Pause),
            "sort_abort" => KeyAction::Sort(SortKey::Abort),
            "calibrate_arm" => KeyAction::Calibrate,
            "calibrate_abort" => KeyAction::CalibrateAbort,
            "record" => KeyAction::Record,
            "register" => KeyAction::Register,
            "time_scale" => KeyAction::TimeScale,
            "resume_bus" => KeyAction::ResumeBus,
            "connect" => KeyAction::Connect,
            "next_tab" => KeyAction::NextTab,
            "log_older" => KeyAction::LogOlder,
            "log_newer" => KeyAction::LogNewer,
            "log_latest" => KeyAction::LogLatest,
            _ => return None,
        })
    }

    /// A short line for the help overlay (it must fit two columns on 80x24).
    pub fn describe(self) -> String {
        match self {
            KeyAction::Help => "this help".into(),
            KeyAction::Quit => "quit (asks if busy)".into(),
            KeyAction::Interrupt => "stop and quit now".into(),
            KeyAction::SelectJoint(j) => format!("select {j}"),
            KeyAction::PreviousJoint => "previous joint".into(),
            KeyAction::NextJoint => "next joint".into(),
            KeyAction::Minus => "jog - (tuning: offset -)".into(),
            KeyAction::Plus => "jog + (tuning: offset +)".into(),
            KeyAction::SmallerStep => "smaller step".into(),
            KeyAction::LargerStep => "larger step".into(),
            KeyAction::Cartesian(axis, sign) => {
                let s = if sign > 0 { '+' } else { '-' };
                format!("tool {s}{} (robot, IK)", axis_name(axis))
            }
            KeyAction::Gripper => "open/close gripper".into(),
            KeyAction::Home => "home pose".into(),
            KeyAction::Survey => "survey pose".into(),
            KeyAction::SoftStop => "soft stop / release".into(),
            KeyAction::TuneOffsets => "offset tuning on/off".into(),
            KeyAction::SaveOffsets => "save offsets (y confirms)".into(),
            KeyAction::Sort(SortKey::Step) => "sort: one step".into(),
            KeyAction::Sort(SortKey::Run) => "sort: run".into(),
            KeyAction::Sort(SortKey::Pause) => "sort: pause".into(),
            KeyAction::Sort(SortKey::Abort) => "sort: abort".into(),
            KeyAction::Calibrate => "calibrate arm (n/r step)".into(),
            KeyAction::CalibrateAbort => "calibration: abort".into(),
            KeyAction::Record => "recording on/off".into(),
            KeyAction::Register => "register the empty board".into(),
            KeyAction::TimeScale => "sim time scale".into(),
            KeyAction::ResumeBus => "resume bus after a fault".into(),
            KeyAction::Connect => "connect the real arm".into(),
            KeyAction::NextTab => "next panel".into(),
            KeyAction::LogOlder => "log: back".into(),
            KeyAction::LogNewer => "log: forward".into(),
            KeyAction::LogLatest => "log: newest".into(),
        }
    }
}

pub fn axis_name(axis: Axis) -> &'static str {
    match axis {
        Axis::X => "x",
        Axis::Y => "y",
        Axis::Z => "z",
    }
}
