//! The marker method (`[workspace] method = "aruco"`): the four corners of every ArUco marker
//! found on the paper margin, PnP with RANSAC and refinement, the RMS checked.

use super::{BoardFix, PoseSource, Registrar, RegistrationMiss};
use crate::vision::VisionError;
use crate::vision::geometry::BoardPose;
use opencv::core::Mat;

impl Registrar<'_> {
    /// The ArUco method: every layout marker found, all four corners of each (sub-pixel
    /// refined by the detector), PnP with RANSAC and refinement, the RMS checked. `guess`
    /// only seeds the solver.
    pub fn find_markers(
        &self,
        gray: &Mat,
        guess: &BoardPose,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let Some(layout) = self.markers else {
            return Ok(Err(RegistrationMiss {
                corners_found: 0,
                rms_px: None,
                reason: "no [workspace.aruco] marker layout".into(),
            }));
        };
        let found = layout.detect(gray)?;
        let miss = |corners: usize, rms: Option<f64>, reason: String| {
            Ok(Err(RegistrationMiss {
                corners_found: corners,
                rms_px: rms,
                reason,
            }))
        };
        if found.len() < self.min_markers.max(1) {
            let ids: Vec<String> = found.iter().map(|f| f.id.to_string()).collect();
            return miss(
                4 * found.len(),
                None,
                format!(
                    "only {} of {} ArUco markers found ({}; at least {} needed)",
                    found.len(),
                    layout.len(),
                    if ids.is_empty() {
                        "none".to_string()
                    } else {
                        format!("ids {}", ids.join(", "))
                    },
                    self.min_markers
                ),
            );
        }
        let mut obj = Vec::new();
        let mut px = Vec::new();
        for f in &found {
            if let Some(c) = layout.corners_of(f.id) {
                obj.extend(c);
                px.extend(f.corners_px);
            }
        }
        let Some((pose, keep, rms)) = self.solve_points(&obj, &px, guess)? else {
            return miss(
                px.len(),
                None,
                "the marker corners do not agree on one board pose (too few RANSAC inliers)".into(),
            );
        };
        if rms > self.settings.max_rms_px {
            return miss(
                keep.len(),
                Some(rms),
                format!(
                    "reprojection RMS {rms:.2} px is above vision.registration.max_rms_px {} px",
                    self.settings.max_rms_px
                ),
            );
        }
        Ok(Ok(BoardFix {
            pose,
            corners_used: keep.len(),
            rms_px: rms,
            source: PoseSource::Aruco,
            corners_px: keep.iter().filter_map(|&i| px.get(i).copied()).collect(),
            corner_ids: Vec::new(),
            check: None,
        }))
    }
}
