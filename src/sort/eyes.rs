//! The rig's eyes for the sort engine: the vision pipeline (board registration at every survey,
//! colour detection) and the grasp check, in the engine's terms.

use super::observe::{GraspVerdict, Perception, Sighting, Survey};
use crate::camera::Frame;
use crate::config::{Config, GraspCheck};
use crate::joint::ArmJointsDeg;
use crate::record::RecordedDetection;
use crate::vision::grasp::check_grasp;
use crate::vision::pipeline::frame_mat;
use crate::vision::{VisionError, VisionPipeline};

pub struct VisionEyes {
    pipeline: VisionPipeline,
    grasp: GraspCheck,
    /// The last survey frame and what was found in it (for recordings).
    last: Option<(Frame, Vec<RecordedDetection>)>,
}

impl VisionEyes {
    pub fn new(config: &Config) -> Result<VisionEyes, VisionError> {
        Ok(VisionEyes {
            pipeline: VisionPipeline::new(config)?,
            grasp: config.vision.grasp.clone(),
            last: None,
        })
    }
}

impl Perception for VisionEyes {
    fn register_empty(
        &mut self,
        frame: &Frame,
        joints_deg: &ArmJointsDeg,
    ) -> Result<String, String> {
        match crate::vision::survey::register_survey(&mut self.pipeline, frame, joints_deg) {
            Ok(Ok(s)) => {
                let [x, y, z] = s.camera_in_board_mm;
                Ok(format!(
                    "board registered ({}): {} corners, {:.2} px; camera at ({x:.1}, {y:.1}, \
                     {z:.1}) mm in the board frame; the tracking starts from it",
                    s.method.name(),
                    s.fix.corners_used,
                    s.fix.rms_px
                ))
            }
            Ok(Err(miss)) => Err(format!(
                "board not found: {} ({} corners)",
                miss.reason, miss.corners_found
            )),
            Err(e) => Err(e.to_string()),
        }
    }

    fn take_last_frame(&mut self) -> Option<(Frame, Vec<RecordedDetection>)> {
        self.last.take()
    }

    fn survey(&mut self, frame: &Frame, joints_deg: &ArmJointsDeg) -> Result<Survey, String> {
        let report = self
            .pipeline
            .process(frame, joints_deg)
            .map_err(|e| e.to_string())?;
        self.last = Some((
            frame.clone(),
            report.detections.iter().map(recorded).collect(),
        ));
        if !report.workspace_found {
            return Err(report
                .registration_note
                .unwrap_or_else(|| "the board was not found".to_string()));
        }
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
        Ok(Survey {
            sightings,
            registration,
        })
    }

    fn grasp(&mut self, frame: &Frame) -> Result<GraspVerdict, String> {
        let mat = frame_mat(frame).map_err(|e| e.to_string())?;
        let r = check_grasp(&mat, &self.grasp).map_err(|e| e.to_string())?;
        let mut detail = format!(
            "area {:.0} px, aspect {:.2}, bottom {:.2}, off-centre {:.2}",
            r.area_px, r.aspect, r.bottom_fraction, r.centre_offset_fraction
        );
        if let Some(why) = &r.reason {
            detail.push_str(&format!(": {why}"));
        }
        Ok(GraspVerdict {
            held: r.held,
            detail,
        })
    }
}

/// A detection as a recording keeps it.
pub fn recorded(d: &crate::vision::Detection) -> RecordedDetection {
    RecordedDetection {
        color: d.color.clone(),
        pixel: d.pixel,
        area_px: d.area_px,
        yaw_deg: d.yaw_deg,
        robot_mm: d.robot_mm,
    }
}
