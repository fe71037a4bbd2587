//! The empty-board registration at the survey pose (`visarm register`, and the console's key):
//! one frame in, the board's pose with how it was found, the outline the workspace mask is
//! drawn from and where the camera is, out. It seeds the pipeline's tracking.

use super::VisionError;
use super::geometry::BoardPose;
use super::pipeline::{VisionPipeline, frame_gray};
use super::register::{BoardFix, RegistrationMiss};
use crate::camera::Frame;
use crate::config::RegistrationMethod;
use crate::joint::ArmJointsDeg;
use nalgebra::Point3;
use opencv::core::Mat;

/// What an empty-board registration found.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyFix {
    pub method: RegistrationMethod,
    pub fix: BoardFix,
    /// The workspace mask's outline (the squares plus `vision.board_margin_mm`, on the board
    /// plane) in the image, distorted px, corner by corner in board order (-x-y, +x-y, +x+y,
    /// -x+y); `None` for a corner behind the camera.
    pub board_outline_px: [Option<[f64; 2]>; 4],
    /// The camera's optical centre in the board frame, mm.
    pub camera_in_board_mm: [f64; 3],
}

impl SurveyFix {
    pub fn pose(&self) -> BoardPose {
        self.fix.pose
    }
}

/// Registers the empty board in `frame`, taken with the arm commanded to `q`, and seeds the
/// pipeline's tracking with the pose. `Err(miss)` says why the board was not found.
pub fn register_survey(
    pipeline: &mut VisionPipeline,
    frame: &Frame,
    q: &ArmJointsDeg,
) -> Result<Result<SurveyFix, RegistrationMiss>, VisionError> {
    let mut gray = Mat::default();
    frame_gray(frame, &mut gray)?;
    let fix = match pipeline.register_empty(&gray, q)? {
        Ok(fix) => fix,
        Err(miss) => return Ok(Err(miss)),
    };
    let outline = pipeline
        .board
        .outline(pipeline.settings.board_margin_mm)
        .map(|c| pipeline.intrinsics.project(&(fix.pose * c)));
    let camera = fix.pose.inverse() * Point3::origin();
    Ok(Ok(SurveyFix {
        method: pipeline.method,
        board_outline_px: outline,
        camera_in_board_mm: [camera.x, camera.y, camera.z],
        fix,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blank_frame_is_a_miss_with_a_reason_and_leaves_no_pose() {
        let config = crate::config::shipped();
        let mut pipeline = VisionPipeline::new(&config).unwrap();
        let frame = Frame {
            width_px: config.camera.width_px,
            height_px: config.camera.height_px,
            bgr: vec![128; (config.camera.width_px * config.camera.height_px * 3) as usize],
            seq: 0,
            timestamp_ms: 0,
        };
        let miss = register_survey(&mut pipeline, &frame, &config.poses.survey_deg)
            .unwrap()
            .unwrap_err();
        assert!(miss.reason.contains("chessboard"), "{}", miss.reason);
        assert!(pipeline.last_good().is_none());
    }
}
