//! What an action's result means to the engine, in one place for both ways of carrying the
//! actions out: the headless runner ([`super::run`], blocking on the bus) and the console's
//! live run ([`super::live`], through the bus thread's events). Each turns what happened into
//! a [`MoveResult`] or a frame; these functions turn that into the engine's [`Outcome`].

use super::action::Outcome;
use super::failure::{ActionError, FrameError, LookError};
use super::observe::{AlignExpectation, GraspExpectation, Perception};
use crate::camera::Frame;
use crate::joint::ArmJointsDeg;
use crate::servo::{BusError, Refusal};

/// How a move ended on the bus.
#[derive(Debug, Clone)]
pub enum MoveResult {
    /// The whole plan ran and was read back.
    Done,
    /// A soft stop ended it between segments (the headless runner has no operator to resume
    /// it; the live run pauses instead and never asks).
    Stopped,
    /// The gate refused it: nothing was sent.
    Refused { refusal: Refusal, pose_known: bool },
    /// The bus failed during it.
    Failed { error: BusError, pose_known: bool },
}

/// The outcome of a move.
pub fn moved(result: MoveResult) -> Outcome {
    match result {
        MoveResult::Done => Outcome::Moved,
        MoveResult::Stopped => Outcome::Failed {
            error: ActionError::Stopped,
            pose_known: true,
        },
        MoveResult::Refused {
            refusal,
            pose_known,
        } => Outcome::Failed {
            error: ActionError::Refused(refusal),
            pose_known,
        },
        MoveResult::Failed { error, pose_known } => Outcome::Failed {
            error: ActionError::Bus(error),
            pose_known,
        },
    }
}

/// The outcome of a survey look at `frame` (or of having none), taken at `commanded`.
pub fn looked(
    eyes: &mut dyn Perception,
    frame: Result<&Frame, FrameError>,
    commanded: &ArmJointsDeg,
) -> Outcome {
    match frame
        .map_err(LookError::from)
        .and_then(|f| eyes.survey(f, commanded))
    {
        Ok(survey) => Outcome::Looked(survey),
        Err(why) => Outcome::LookFailed(why),
    }
}

/// The outcome of a grasp check on `frame`, with what the same frame shows of the board (a
/// frame the board cannot be read in still gives a verdict).
pub fn checked(
    eyes: &mut dyn Perception,
    frame: Result<&Frame, FrameError>,
    commanded: &ArmJointsDeg,
    expected: &GraspExpectation,
) -> Outcome {
    let result = frame.map_err(LookError::from).and_then(|f| {
        let verdict = eyes.grasp(f, expected)?;
        Ok((verdict, eyes.board_in_check(f, commanded, expected)))
    });
    match result {
        Ok((verdict, board)) => Outcome::Checked { verdict, board },
        Err(e) => Outcome::Failed {
            error: ActionError::GraspCheck(e),
            pose_known: true,
        },
    }
}

/// The outcome of the visual servo's look at `frame` (a frame that cannot be had, or a cube
/// not found, measures nothing: the engine descends as planned).
pub fn aligned(
    eyes: &mut dyn Perception,
    frame: Result<&Frame, FrameError>,
    expected: &AlignExpectation,
) -> Outcome {
    match frame
        .map_err(LookError::from)
        .and_then(|f| eyes.align(f, expected))
    {
        Ok(m) => Outcome::Aligned(m),
        Err(why) => Outcome::AlignFailed(why),
    }
}
