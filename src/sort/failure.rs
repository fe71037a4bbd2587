//! Why a step of the sort run gave nothing, as typed values that keep their cause: no frame
//! ([`FrameError`]), a look that saw nothing usable ([`LookError`]), an action that failed so
//! that the run must stop ([`ActionError`]), and the fault that stopped it ([`Fault`]). Each
//! one's text is what the log, the run report and a recording's events show; the cause is its
//! `source()`. Outcomes are compared in tests, and some causes (OpenCV's, the bus's) cannot be:
//! two of these are equal when they are the same kind and read the same.

use super::action::{Action, CubeTag, Outcome};
use super::plan::PlanError;
use crate::camera::CameraError;
use crate::record::ReplayError;
use crate::servo::{BusError, Refusal};
use crate::vision::VisionError;
use std::sync::Arc;

/// Why a rig gave no frame to look at.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FrameError {
    /// The camera gave none (timed out, stopped, failed).
    #[error("{0}")]
    Camera(#[source] CameraError),
    /// A replayed recording has no frame left for this look.
    #[error("the recording has no more frames")]
    RecordingEnded,
    /// A replayed recording's frame cannot be read.
    #[error("{0}")]
    Recording(#[source] Arc<ReplayError>),
}

/// Why a look (the survey, the grasp check, the visual servo's) gave nothing usable.
#[derive(Debug, Clone, thiserror::Error)]
pub enum LookError {
    /// No frame to look at.
    #[error("{0}")]
    Frame(#[source] FrameError),
    /// The vision code failed on the frame.
    #[error("{0}")]
    Vision(#[source] Arc<VisionError>),
    /// The board was not found in a survey frame: the registration's reason (which says when
    /// there was no earlier pose to fall back on).
    #[error("{reason}")]
    BoardNotFound { reason: String },
    /// The empty board was not found for the registration that seeds the tracking.
    #[error("board not found: {reason} ({corners_found} corners)")]
    EmptyBoardNotFound {
        reason: String,
        corners_found: usize,
    },
    /// The visual servo measured nothing (no blob of the cube's colour where expected).
    #[error("{reason}")]
    NotMeasured { reason: String },
    /// These eyes do not do that kind of look.
    #[error("these eyes cannot {what}")]
    Unsupported { what: &'static str },
}

/// Why an action failed so that the run faults.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ActionError {
    /// The gate refused the move: nothing was sent (the refusal names the gate itself).
    #[error("{0}")]
    Refused(#[source] Refusal),
    /// The bus failed during the move.
    #[error("{0}")]
    Bus(#[source] BusError),
    /// A soft stop ended the move between segments.
    #[error("stopped before the end of the move")]
    Stopped,
    /// The grasp check could not judge the frame.
    #[error("grasp check: {0}")]
    GraspCheck(#[source] LookError),
}

/// Why the run stopped until it is resumed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum Fault {
    /// An action failed (on the bus, at the gate, in the grasp check).
    #[error("{action} failed: {error}{}", if *pose_known { "" } else { "; the pose is unknown" })]
    Failed {
        action: Box<Action>,
        #[source]
        error: ActionError,
        pose_known: bool,
    },
    /// Surveys failed in a row up to the limit: the last one's reason.
    #[error("no usable survey {looks} times in a row: {last}")]
    Blind {
        looks: u32,
        #[source]
        last: LookError,
    },
    /// A cube in the jaws has no way to its bin.
    #[error("{cube} is {} but cannot be placed: {error}", if *checked { "held" } else { "lifted" })]
    CannotPlace {
        cube: CubeTag,
        /// The grasp check said it is held (else it was lifted without a check).
        checked: bool,
        #[source]
        error: PlanError,
    },
    /// The bus halted while the run waited or looked (not in the run's own move).
    #[error("the bus halted while the run waited ({0}): the pose is unknown")]
    Halted(#[source] BusError),
    /// An outcome that is not an answer to the action (a bug of whoever drives the engine).
    #[error("internal: '{outcome}' does not answer '{action}'")]
    Unanswered {
        action: Box<Action>,
        outcome: Box<Outcome>,
    },
    /// A visual servo look with no grasp under way (a bug of the engine).
    #[error("internal: {cube} was looked at with no grasp under way")]
    NoGraspUnderWay { cube: CubeTag },
}

impl From<CameraError> for FrameError {
    fn from(e: CameraError) -> FrameError {
        FrameError::Camera(e)
    }
}

impl From<ReplayError> for FrameError {
    fn from(e: ReplayError) -> FrameError {
        FrameError::Recording(Arc::new(e))
    }
}

impl From<FrameError> for LookError {
    fn from(e: FrameError) -> LookError {
        LookError::Frame(e)
    }
}

impl From<VisionError> for LookError {
    fn from(e: VisionError) -> LookError {
        LookError::Vision(Arc::new(e))
    }
}

/// Equal when of the same kind and reading the same (see the module's comment).
macro_rules! eq_by_kind_and_text {
    ($($t:ty),*) => {$(
        impl PartialEq for $t {
            fn eq(&self, other: &Self) -> bool {
                std::mem::discriminant(self) == std::mem::discriminant(other)
                    && self.to_string() == other.to_string()
            }
        }
    )*};
}

eq_by_kind_and_text!(FrameError, LookError, ActionError, Fault);

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error;

    #[test]
    fn the_cause_is_the_source_and_its_text_is_said_once() {
        let e = ActionError::Refused(Refusal::PoseUnknown);
        let text = e.to_string();
        assert_eq!(text, Refusal::PoseUnknown.to_string());
        assert_eq!(text.matches("refused by the safety gate").count(), 1);
        let source = e.source().map(|s| s.to_string());
        assert_eq!(source, Some(Refusal::PoseUnknown.to_string()));
    }

    #[test]
    fn equal_means_same_kind_and_same_text() {
        let a = LookError::BoardNotFound { reason: "x".into() };
        let b = LookError::NotMeasured { reason: "x".into() };
        assert_eq!(a.to_string(), b.to_string());
        assert_ne!(a, b);
        assert_eq!(a, LookError::BoardNotFound { reason: "x".into() });
        assert_ne!(a, LookError::BoardNotFound { reason: "y".into() });
    }

    #[test]
    fn a_grasp_check_that_failed_keeps_the_look_as_its_cause() {
        let e = ActionError::GraspCheck(LookError::Frame(FrameError::Camera(CameraError::Timeout)));
        assert_eq!(
            e.to_string(),
            "grasp check: no camera frame arrived in time"
        );
        let look = e.source().map(|s| s.to_string());
        assert_eq!(look.as_deref(), Some("no camera frame arrived in time"));
    }
}
