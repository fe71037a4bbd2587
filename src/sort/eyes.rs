//! The rig's eyes for the sort engine: the vision pipeline (board registration at every survey,
//! colour detection), the visual servo's look at the approach point and the grasp check, in the
//! engine's terms.

use super::failure::LookError;
use super::observe::{
    AlignExpectation, AlignMeasure, GraspExpectation, GraspVerdict, Perception, Sighting, Survey,
};
use crate::camera::Frame;
use crate::config::{Config, RegistrationMethod};
use crate::joint::ArmJointsDeg;
use crate::vision::grasp::{BoardCube, Expected, GraspChecker};
use crate::vision::jaw_view::contains;
use crate::vision::pipeline::frame_mat;
use crate::vision::{Detection, VisionError, VisionPipeline};

pub struct VisionEyes {
    pipeline: VisionPipeline,
    grasp: GraspChecker,
    aligner: crate::vision::align::Aligner,
    /// The last survey frame and what was found in it (for recordings).
    last: Option<(Frame, Vec<Detection>)>,
    /// The board pose the last survey or registration found in its own frame (the gauge's).
    board_pose: Option<crate::vision::geometry::BoardPose>,
}

impl VisionEyes {
    pub fn new(config: &Config) -> Result<VisionEyes, VisionError> {
        Ok(VisionEyes {
            pipeline: VisionPipeline::new(config)?,
            grasp: GraspChecker::new(config)?,
            aligner: crate::vision::align::Aligner::new(config)?,
            last: None,
            board_pose: None,
        })
    }
}

impl VisionEyes {
    /// Registration from FK alone (tracked with the search, or the markers) and the cubes.
    fn board_from_fk(
        &mut self,
        frame: &Frame,
        joints_deg: &ArmJointsDeg,
    ) -> Result<crate::vision::FrameReport, VisionError> {
        let bgr = frame_mat(frame)?;
        let mut gray = opencv::core::Mat::default();
        crate::vision::pipeline::frame_gray(frame, &mut gray)?;
        let fk = self.pipeline.fk_pose(joints_deg);
        let registrar = self.pipeline.registrar();
        let fix = match self.pipeline.method {
            RegistrationMethod::Aruco => registrar.find_markers(&gray, &fk)?,
            RegistrationMethod::Checkerboard => registrar.track(&gray, &fk, true)?,
        };
        let (fix, note) = match fix {
            Ok(f) => (Some(f), None),
            Err(miss) => (None, Some(miss.reason)),
        };
        let detections = match &fix {
            Some(f) => self.pipeline.detect(&bgr, Some(f.pose))?,
            None => Vec::new(),
        };
        Ok(crate::vision::FrameReport {
            workspace_found: fix.is_some(),
            corners_used: fix.as_ref().map_or(0, |f| f.corners_used),
            reprojection_rms_px: fix.as_ref().map(|f| f.rms_px),
            pose_source: if fix.is_some() {
                "tracked from FK"
            } else {
                "none"
            }
            .to_string(),
            registration_note: note,
            pose_check: fix.as_ref().and_then(|f| f.check.clone()),
            detections,
            // Not detected without a pose: nothing from an earlier frame.
            maybe_hidden: match fix {
                Some(_) => self.pipeline.hidden_noted(),
                None => Vec::new(),
            },
        })
    }
}

impl Perception for VisionEyes {
    fn register_empty(
        &mut self,
        frame: &Frame,
        joints_deg: &ArmJointsDeg,
    ) -> Result<String, LookError> {
        match crate::vision::survey::register_survey(&mut self.pipeline, frame, joints_deg)? {
            Ok(s) => {
                self.board_pose = Some(s.fix.pose);
                let [x, y, z] = s.camera_in_board_mm;
                Ok(format!(
                    "board registered ({}): {} corners, {:.2} px; camera at ({x:.1}, {y:.1}, \
                     {z:.1}) mm in the board frame; the tracking starts from it",
                    s.method.name(),
                    s.fix.corners_used,
                    s.fix.rms_px
                ))
            }
            Err(miss) => Err(LookError::EmptyBoardNotFound {
                reason: miss.reason,
                corners_found: miss.corners_found,
            }),
        }
    }

    fn take_last_frame(&mut self) -> Option<(Frame, Vec<Detection>)> {
        self.last.take()
    }

    fn take_board_pose(&mut self) -> Option<crate::vision::geometry::BoardPose> {
        self.board_pose.take()
    }

    fn survey(&mut self, frame: &Frame, joints_deg: &ArmJointsDeg) -> Result<Survey, LookError> {
        let report = self.pipeline.process(frame, joints_deg)?;
        self.last = Some((frame.clone(), report.detections.clone()));
        if report.workspace_found && !matches!(report.pose_source.as_str(), "fallback" | "none") {
            self.board_pose = self.pipeline.last_good();
        }
        if !report.workspace_found {
            return Err(LookError::BoardNotFound {
                reason: report
                    .registration_note
                    .unwrap_or_else(|| "the board was not found".to_string()),
            });
        }
        Ok(survey_of(&report))
    }

    /// The board seen from the lift pose: only with a pose found in this very frame from the
    /// FK prediction (a pose carried over from another frame was taken at another pose of the
    /// arm), without the cube in the jaws and the fingers (they are no cubes on the board).
    /// The tracking's prior for the surveys stays as it was.
    fn board_in_check(
        &mut self,
        frame: &Frame,
        joints_deg: &ArmJointsDeg,
        _expected: &GraspExpectation,
    ) -> Option<Survey> {
        let report = self.board_from_fk(frame, joints_deg).ok()?;
        self.last = Some((frame.clone(), report.detections.clone()));
        if !report.workspace_found {
            return None;
        }
        let view = self.grasp.view();
        let mut hands = view.fingers(joints_deg);
        hands.extend(
            view.offsets_mm()
                .into_iter()
                .filter_map(|(a, h)| view.held_cube(joints_deg, a, h)),
        );
        let mut survey = survey_of(&report);
        survey
            .sightings
            .retain(|s| !hands.iter().any(|o| contains(o, s.pixel)));
        Some(survey)
    }

    /// The cube below the open jaws against where it appears when they are exactly over it.
    /// The frame is kept for recordings with what the board tracked from FK shows in it (the
    /// surveys' tracking prior stays as it was).
    fn align(
        &mut self,
        frame: &Frame,
        expected: &AlignExpectation,
    ) -> Result<AlignMeasure, LookError> {
        let mat = frame_mat(frame)?;
        let r = self.aligner.measure(
            &mat,
            &expected.joints_deg,
            &crate::vision::align::Target {
                color: &expected.color,
                yaw_deg: expected.yaw_deg,
                in_jaws_mm: expected.cube_in_jaws_mm,
                others_mm: &expected.others_mm,
            },
        )?;
        // The grasp check at the lift pose sees the jaws through the same bracket.
        if let Some(turn) = self.aligner.camera_turn() {
            self.grasp.turn_camera(turn);
        }
        let detections = self
            .board_from_fk(frame, &expected.joints_deg)
            .map(|r| r.detections)
            .unwrap_or_default();
        self.last = Some((frame.clone(), detections));
        let [ex, ey] = r.expected_px;
        let mut jaws = match (&r.jaws, &r.jaws_missed) {
            (Some(t), _) => format!(
                "; jaw fingers ({:+.0}, {:+.0}) px from the mount's place ({:.0} % dark, {:.0} \
                 % around)",
                t.shift_px[0],
                t.shift_px[1],
                100.0 * t.inside_dark,
                100.0 * t.ring_dark
            ),
            (None, Some(why)) => format!("; {why}"),
            (None, None) => String::new(),
        };
        if let Some([tx, ty]) = r.turn_deg {
            jaws.push_str(&format!(
                "; camera turned ({tx:+.2}, {ty:+.2}) deg beyond the mount (median of {} looks)",
                r.turns_used
            ));
        }
        match (r.seen_px, r.shift_mm) {
            (Some([sx, sy]), Some(shift_mm)) => Ok(AlignMeasure {
                shift_mm,
                jaws_seen: r.turns_used > 0,
                detail: format!(
                    "{} blob of {:.0} px at ({sx:.0}, {sy:.0}) px, expected {:.0} px at ({ex:.0}, \
                     {ey:.0}) px: ({:+.0}, {:+.0}) px{jaws}",
                    expected.color,
                    r.blob_px,
                    r.expected_area_px,
                    sx - ex,
                    sy - ey
                ),
            }),
            _ => Err(LookError::NotMeasured {
                reason: format!(
                    "{}{jaws}",
                    r.reason.unwrap_or_else(|| "nothing measured".to_string())
                ),
            }),
        }
    }

    fn grasp(
        &mut self,
        frame: &Frame,
        expected: &GraspExpectation,
    ) -> Result<GraspVerdict, LookError> {
        let mat = frame_mat(frame)?;
        let board: Vec<BoardCube> = expected
            .board
            .iter()
            .map(|s| BoardCube {
                top_mm: s.top_mm,
                yaw_deg: s.yaw_deg,
            })
            .collect();
        let r = self.grasp.check(
            &mat,
            &Expected {
                color: &expected.color,
                joints_deg: expected.joints_deg,
                board: &board,
            },
        )?;
        let mut detail = match &r.best_color {
            Some(c) => format!(
                "{c} fills {:.0} % of {:.0} px and {:.0} % of the {:.0} px clear of the \
                 board's cubes, offset ({:.0}, {:.0}) mm",
                100.0 * r.whole_coverage,
                r.visible_px,
                100.0 * r.clear_coverage,
                r.clear_px,
                r.offset_mm[0],
                r.offset_mm[1]
            ),
            None => "nothing measured".to_string(),
        };
        if r.kept_out > 0 {
            detail.push_str(&format!("; {} board cube(s) kept out", r.kept_out));
        }
        if let Some(why) = &r.reason {
            detail.push_str(&format!(": {why}"));
        }
        let wrong_color = r.caught.filter(|c| *c != expected.color);
        Ok(GraspVerdict {
            held: r.held,
            detail,
            wrong_color,
            undecided: !r.judged,
        })
    }
}

/// A frame's report in the engine's terms.
fn survey_of(report: &crate::vision::FrameReport) -> Survey {
    let mut registration = match report.reprojection_rms_px {
        Some(rms) => format!(
            "{}: {} corners, {rms:.2} px",
            report.pose_source, report.corners_used
        ),
        None => format!("{}: {} corners", report.pose_source, report.corners_used),
    };
    if let Some(check) = &report.pose_check {
        registration.push_str(&format!("; {check}"));
    }
    let sightings = report
        .detections
        .iter()
        .filter_map(|d| {
            d.robot_mm.map(|top_mm| Sighting {
                color: d.color.clone(),
                top_mm,
                yaw_deg: d.yaw_deg,
                pixel: d.pixel,
                area_px: d.area_px,
            })
        })
        .collect();
    Survey {
        sightings,
        registration,
        maybe_hidden: report.maybe_hidden.iter().map(|h| h.to_string()).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::cubes::MaybeHidden;

    #[test]
    fn a_blob_with_no_cubes_shape_reaches_the_survey_and_so_the_run_log() {
        let hidden = MaybeHidden {
            color: "red".into(),
            pixel: [640.0, 300.0],
            area_px: 2100.0,
            cube_top_px: Some(1800.0),
        };
        let report = crate::vision::FrameReport {
            workspace_found: true,
            corners_used: 40,
            reprojection_rms_px: Some(0.3),
            pose_source: "tracked".into(),
            registration_note: None,
            pose_check: None,
            detections: Vec::new(),
            maybe_hidden: vec![hidden.clone()],
        };
        let survey = survey_of(&report);
        assert_eq!(survey.maybe_hidden, vec![hidden.to_string()]);
        assert!(survey.maybe_hidden[0].contains("a cube may be hidden"));
        assert!(survey.sightings.is_empty());
    }
}
