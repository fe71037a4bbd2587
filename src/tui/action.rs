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
pub enum Action {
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

impl Action {
    /// The action a config name stands for (`console.keys.<name>`).
    pub fn from_name(name: &str) -> Option<Action> {
        let joint = |n: usize| Joint::ALL.get(n).copied().map(Action::SelectJoint);
        Some(match name {
            "help" => Action::Help,
            "quit" => Action::Quit,
            "joint_1" => return joint(0),
            "joint_2" => return joint(1),
            "joint_3" => return joint(2),
            "joint_4" => return joint(3),
            "joint_5" => return joint(4),
            "joint_6" => return joint(5),
            "previous_joint" => Action::PreviousJoint,
            "next_joint" => Action::NextJoint,
            "minus" => Action::Minus,
            "plus" => Action::Plus,
            "smaller_step" => Action::SmallerStep,
            "larger_step" => Action::LargerStep,
            "x_plus" => Action::Cartesian(Axis::X, 1),
            "x_minus" => Action::Cartesian(Axis::X, -1),
            "y_plus" => Action::Cartesian(Axis::Y, 1),
            "y_minus" => Action::Cartesian(Axis::Y, -1),
            "z_plus" => Action::Cartesian(Axis::Z, 1),
            "z_minus" => Action::Cartesian(Axis::Z, -1),
            "gripper" => Action::Gripper,
            "home" => Action::Home,
            "survey" => Action::Survey,
            "soft_stop" => Action::SoftStop,
            "tune_offsets" => Action::TuneOffsets,
            "save_offsets" => Action::SaveOffsets,
            "sort_step" => Action::Sort(SortKey::Step),
            "sort_run" => Action::Sort(SortKey::Run),
            "sort_pause" => Action::Sort(SortKey::Pause),
            "sort_abort" => Action::Sort(SortKey::Abort),
            "record" => Action::Record,
            "register" => Action::Register,
            "time_scale" => Action::TimeScale,
            "resume_bus" => Action::ResumeBus,
            "connect" => Action::Connect,
            "next_tab" => Action::NextTab,
            "log_older" => Action::LogOlder,
            "log_newer" => Action::LogNewer,
            "log_latest" => Action::LogLatest,
            _ => return None,
        })
    }

    /// A short line for the help overlay (it must fit two columns on 80x24).
    pub fn describe(self) -> String {
        match self {
            Action::Help => "this help".into(),
            Action::Quit => "quit (asks if busy)".into(),
            Action::Interrupt => "stop and quit now".into(),
            Action::SelectJoint(j) => format!("select {j}"),
            Action::PreviousJoint => "previous joint".into(),
            Action::NextJoint => "next joint".into(),
            Action::Minus => "jog - (tuning: offset -)".into(),
            Action::Plus => "jog + (tuning: offset +)".into(),
            Action::SmallerStep => "smaller step".into(),
            Action::LargerStep => "larger step".into(),
            Action::Cartesian(axis, sign) => {
                let s = if sign > 0 { '+' } else { '-' };
                format!("tool {s}{} (robot, IK)", axis_name(axis))
            }
            Action::Gripper => "open/close gripper".into(),
            Action::Home => "home pose".into(),
            Action::Survey => "survey pose".into(),
            Action::SoftStop => "soft stop / release".into(),
            Action::TuneOffsets => "offset tuning on/off".into(),
            Action::SaveOffsets => "save offsets (y confirms)".into(),
            Action::Sort(SortKey::Step) => "sort: one step".into(),
            Action::Sort(SortKey::Run) => "sort: run".into(),
            Action::Sort(SortKey::Pause) => "sort: pause".into(),
            Action::Sort(SortKey::Abort) => "sort: abort".into(),
            Action::Record => "recording on/off".into(),
            Action::Register => "register the empty board".into(),
            Action::TimeScale => "sim time scale".into(),
            Action::ResumeBus => "resume bus after a fault".into(),
            Action::Connect => "connect the real arm".into(),
            Action::NextTab => "next panel".into(),
            Action::LogOlder => "log: back".into(),
            Action::LogNewer => "log: forward".into(),
            Action::LogLatest => "log: newest".into(),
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
