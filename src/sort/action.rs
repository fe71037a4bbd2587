//! What the engine asks for next, and what happened when it was done.

use super::failure::{ActionError, LookError};
use super::observe::{AlignExpectation, AlignMeasure, GraspExpectation, GraspVerdict, Survey};
use crate::joint::ArmJointsDeg;
use std::fmt;

/// A cube as the log names it: "red cube #2".
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CubeTag {
    pub id: usize,
    pub color: String,
}

impl fmt::Display for CubeTag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} cube #{}", self.color, self.id)
    }
}

/// Why the arm goes somewhere: shown to the operator before the step runs.
#[derive(Debug, Clone, PartialEq)]
pub enum Purpose {
    Survey,
    AbovePick {
        cube: CubeTag,
    },
    Descend {
        cube: CubeTag,
    },
    CloseJaws {
        cube: CubeTag,
    },
    Lift {
        cube: CubeTag,
    },
    /// Relax the jaws to the hold angle so the servo does not stall on the cube.
    Relax {
        cube: CubeTag,
    },
    AboveBin {
        cube: CubeTag,
    },
    IntoBin {
        cube: CubeTag,
    },
    OpenJaws {
        cube: CubeTag,
    },
    LeaveBin {
        cube: CubeTag,
    },
    /// Lower a cube caught instead of the one aimed at back where it was taken (a colour
    /// without a bin).
    PutBack {
        cube: CubeTag,
    },
    /// Open the jaws after a failed grasp before looking again.
    Release,
    /// One joint of a joint-by-joint move (`--motion original`).
    Joint {
        joint: &'static str,
    },
}

/// One step of a sort run.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// One bus move (through the gate) to these joint angles and gripper angle.
    Move {
        joints_deg: ArmJointsDeg,
        gripper_deg: f64,
        purpose: Purpose,
        /// The tool point it reaches, robot frame, mm (for the log and the map).
        tool_mm: [f64; 3],
        /// Which IK candidate was used, when one was.
        candidate: Option<super::plan::IkChoice>,
    },
    /// Let the arm stand for this long (settling, or the original's fixed sleeps), ms.
    Wait { ms: u64 },
    /// Take a frame at the survey pose: register the board, detect the cubes.
    Look,
    /// Take a frame where the arm stands (the lift pose) and judge whether the jaws hold the
    /// cube aimed at.
    CheckGrasp {
        cube: CubeTag,
        expected: GraspExpectation,
    },
    /// Take a frame at the approach point above a cube (the visual servo) and measure how far
    /// the cube lies from where the open jaws are; `look` counts the looks of this grasp.
    Align {
        cube: CubeTag,
        expected: AlignExpectation,
        look: u32,
    },
    /// Every cube is sorted or given up.
    Finish,
}

/// What executing an [`Action`] gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Moved,
    Waited,
    Looked(Survey),
    /// No usable frame or no board: the survey failed.
    LookFailed(LookError),
    /// The grasp check, and what the same frame shows of the board (so that the next pick
    /// can be planned from fresh positions without another trip to the survey pose).
    Checked {
        verdict: GraspVerdict,
        board: Option<Survey>,
    },
    /// The visual servo's look: the cube's offset from the jaws on the board.
    Aligned(AlignMeasure),
    /// The look measured nothing (no blob of the cube's colour near where it is expected).
    AlignFailed(LookError),
    /// The action failed (the bus, the gate, the grasp check): the engine faults and sends
    /// nothing more until resumed.
    Failed {
        error: ActionError,
        pose_known: bool,
    },
}

impl fmt::Display for Outcome {
    /// One line for the log and the recording's events.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Moved => write!(f, "moved"),
            Outcome::Waited => write!(f, "waited"),
            Outcome::Looked(s) => {
                write!(f, "{} cube(s); board {}", s.sightings.len(), s.registration)
            }
            Outcome::LookFailed(why) => write!(f, "survey failed: {why}"),
            Outcome::Checked { verdict: v, .. } => match &v.wrong_color {
                Some(c) => write!(f, "caught a {c} cube ({})", v.detail),
                None => write!(
                    f,
                    "{} ({})",
                    if v.held { "held" } else { "not held" },
                    v.detail
                ),
            },
            Outcome::Aligned(m) => {
                let [x, y, z] = m.shift_mm;
                write!(
                    f,
                    "cube off the jaws by ({x:.1}, {y:.1}, {z:.1}) mm ({})",
                    m.detail
                )
            }
            Outcome::AlignFailed(why) => write!(f, "alignment not measured: {why}"),
            Outcome::Failed { error, .. } => write!(f, "failed: {error}"),
        }
    }
}

impl fmt::Display for Purpose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Purpose::Survey => write!(f, "go to the survey pose"),
            Purpose::AbovePick { cube } => write!(f, "move above {cube}"),
            Purpose::Descend { cube } => write!(f, "descend onto {cube}"),
            Purpose::CloseJaws { cube } => write!(f, "close the jaws on {cube}"),
            Purpose::Lift { cube } => write!(f, "lift {cube}"),
            Purpose::Relax { cube } => write!(f, "relax the jaws on {cube}"),
            Purpose::AboveBin { cube } => write!(f, "carry {cube} above its bin"),
            Purpose::IntoBin { cube } => write!(f, "lower {cube} into its bin"),
            Purpose::OpenJaws { cube } => write!(f, "drop {cube}"),
            Purpose::LeaveBin { cube } => write!(f, "leave the bin of {cube}"),
            Purpose::PutBack { cube } => write!(f, "put {cube} back"),
            Purpose::Release => write!(f, "open the jaws"),
            Purpose::Joint { joint } => write!(f, "move the {joint}"),
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Move {
                purpose,
                tool_mm: [x, y, z],
                candidate,
                ..
            } => {
                write!(f, "{purpose} at ({x:.0}, {y:.0}, {z:.0})")?;
                match candidate {
                    Some(c) => write!(f, " with candidate {}", c.index),
                    None => Ok(()),
                }
            }
            Action::Wait { ms } => write!(f, "wait {ms} ms"),
            Action::Look => write!(f, "look at the board"),
            Action::CheckGrasp { cube, .. } => write!(f, "check the grasp of {cube}"),
            Action::Align { cube, look, .. } => {
                write!(f, "look at {cube} from the approach point (look {look})")
            }
            Action::Finish => write!(f, "finish"),
        }
    }
}
