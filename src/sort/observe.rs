//! What the engine learns from the camera, in its own terms: the vision pipeline's output is
//! mapped onto these at the edge, so the engine never depends on how a frame was processed (and
//! never sees the simulator's truth).

use super::failure::LookError;

/// One cube seen in a survey frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    pub color: String,
    /// Centre of the cube's top face, robot frame, mm.
    pub top_mm: [f64; 3],
    /// Yaw of the cube's faces about the robot z axis, deg (only mod 90 matters).
    pub yaw_deg: f64,
    /// Where it is in the frame, px (for the log).
    pub pixel: [f64; 2],
    pub area_px: f64,
}

/// One survey: the board registration and what was found on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    pub sightings: Vec<Sighting>,
    /// How the board pose was found ("45 corners, 0.31 px" or "last good pose: 3 corners").
    pub registration: String,
    /// Blobs of a cube's colour and size with no cube's shape (cut by something in front,
    /// the jaws' fingers say), one line each: a cube may be hidden there. Logged; nothing is
    /// planned from them.
    pub maybe_hidden: Vec<String>,
}

/// What the grasp check expects to see between the jaws.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspExpectation {
    /// The colour of the cube aimed at.
    pub color: String,
    /// The joints the arm is commanded to for the check (the lift pose).
    pub joints_deg: crate::joint::ArmJointsDeg,
    /// The cubes on the board where the engine last saw them (the one aimed at among them:
    /// missed, it still lies there), to be kept out of the check.
    pub board: Vec<Sighting>,
}

/// The grasp check, with the numbers it measured.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspVerdict {
    /// The cube aimed at is between the jaws.
    pub held: bool,
    /// What was measured, for the log ("blue fills 93 % of 9120 px").
    pub detail: String,
    /// A cube of another colour is between the jaws instead (a wrong catch): its colour.
    pub wrong_color: Option<String>,
    /// The view could not tell (the board's cubes behind all of the jaws' contents in view):
    /// not held for want of a view; the engine looks again from the survey pose.
    pub undecided: bool,
}

/// What the visual servo looks for at the approach point.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignExpectation {
    /// The colour of the cube aimed at.
    pub color: String,
    /// The joints the arm is commanded to (the approach point).
    pub joints_deg: crate::joint::ArmJointsDeg,
    /// Yaw of its faces about the robot z axis, deg, as the survey saw it.
    pub yaw_deg: f64,
    /// Where the plan puts the cube's centre in the jaw frame at the approach point, mm.
    pub cube_in_jaws_mm: [f64; 3],
    /// Where the other cubes of its colour on the board lie from it (robot x, y, z), mm, as
    /// the surveys saw them: a blob where one of them is expected is not the target.
    pub others_mm: Vec<[f64; 3]>,
}

/// One look of the visual servo.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignMeasure {
    /// The cube's offset from where the jaws are over, robot x, y and z, mm (z from its
    /// apparent size; 0 when the look could not tell): the correction of the target.
    pub shift_mm: [f64; 3],
    /// The offset is measured from the jaws the camera saw (a look of the run found the
    /// fingers, so the camera's turn beyond the mount is known), not from the mount's idea of
    /// them: the run's estimate of the joint errors learns only from such looks.
    pub jaws_seen: bool,
    /// What was measured, for the log ("seen 14 px right, 3 px down of where expected").
    pub detail: String,
}

/// Turns frames into what the engine needs: the vision pipeline on a rig, anything else in
/// tests. `survey` gets the joint angles the arm was commanded to, so that the board can be
/// predicted from FK and the camera mount before it is found.
pub trait Perception {
    fn survey(
        &mut self,
        frame: &crate::camera::Frame,
        joints_deg: &crate::joint::ArmJointsDeg,
    ) -> Result<Survey, LookError>;
    fn grasp(
        &mut self,
        frame: &crate::camera::Frame,
        expected: &GraspExpectation,
    ) -> Result<GraspVerdict, LookError>;

    /// What a grasp check's frame (taken at `joints_deg`, away from the survey pose) shows of
    /// the board, when it can be read there: the cubes near the pick seen afresh.
    fn board_in_check(
        &mut self,
        frame: &crate::camera::Frame,
        joints_deg: &crate::joint::ArmJointsDeg,
        _expected: &GraspExpectation,
    ) -> Option<Survey> {
        self.survey(frame, joints_deg).ok()
    }

    /// The visual servo's look at the approach point: how far the cube lies from the jaws.
    fn align(
        &mut self,
        _frame: &crate::camera::Frame,
        _expected: &AlignExpectation,
    ) -> Result<AlignMeasure, LookError> {
        Err(LookError::Unsupported { what: "align" })
    }

    /// Registers the empty board in `frame` (taken at `joints_deg`) and seeds the tracking;
    /// what was found, for the log.
    fn register_empty(
        &mut self,
        _frame: &crate::camera::Frame,
        _joints_deg: &crate::joint::ArmJointsDeg,
    ) -> Result<String, LookError> {
        Err(LookError::Unsupported {
            what: "register the board",
        })
    }

    /// The frame the last survey looked at and what was found in it, once (for recordings).
    fn take_last_frame(&mut self) -> Option<(crate::camera::Frame, Vec<crate::vision::Detection>)> {
        None
    }

    /// The board pose the last survey or empty-board registration found in its own frame
    /// (not one carried over), once (for the console's tuning gauge).
    fn take_board_pose(&mut self) -> Option<crate::vision::geometry::BoardPose> {
        None
    }
}
