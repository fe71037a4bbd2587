//! The empty-board method: OpenCV's `findChessboardCorners` finds the whole grid; which of the
//! grid's orderings is the board frame's is decided by the camera's side and the squares' shades.

use super::gray_view::GrayView;
use super::solve::subpix_criteria;
use super::{BoardFix, PoseCheck, PoseSource, Registrar, RegistrationMiss, RunnerUp};
use crate::vision::VisionError;
use crate::vision::geometry::BoardPose;
use nalgebra::Point3;
use opencv::core::{Mat, Point2f, Size, Vector};

/// The grid's orderings as [`BoardGeometry::orderings`](crate::workspace::BoardGeometry::orderings)
/// lists them, for the report.
const ORDERINGS: [&str; 4] = [
    "as found",
    "rotated 180 deg",
    "mirrored along x",
    "mirrored along y",
];

impl Registrar<'_> {
    /// The empty-board method: OpenCV finds the whole grid. Of its orderings, those that put
    /// the camera in front of the board are scored by the squares' shades and the paper
    /// around them; `prior` picks only between orderings that score alike (a board whose
    /// squares look the same turned by 180 deg). `quick` lets OpenCV give up early on a frame
    /// without the whole board (the per-frame fallback; an empty-board registration is not).
    pub fn find_chessboard(
        &self,
        gray: &Mat,
        prior: &BoardPose,
        quick: bool,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let s = self.settings;
        let miss = |corners_found: usize, rms_px: Option<f64>, reason: String| {
            Ok(Err(RegistrationMiss {
                corners_found,
                rms_px,
                reason,
            }))
        };
        let size = Size::new(self.board.cols() as i32, self.board.rows() as i32);
        let mut found = Vector::<Point2f>::new();
        let mut flags =
            opencv::calib3d::CALIB_CB_ADAPTIVE_THRESH | opencv::calib3d::CALIB_CB_NORMALIZE_IMAGE;
        if quick {
            flags |= opencv::calib3d::CALIB_CB_FAST_CHECK;
        }
        if !opencv::calib3d::find_chessboard_corners(gray, size, &mut found, flags)? {
            return miss(
                0,
                None,
                format!(
                    "OpenCV's chessboard finder did not find the {} x {} inner corners \
                     (is the whole board in view and nothing on it?)",
                    self.board.cols(),
                    self.board.rows()
                ),
            );
        }
        let w = s.fine_window_px as i32;
        opencv::imgproc::corner_sub_pix(
            gray,
            &mut found,
            Size::new(w, w),
            Size::new(-1, -1),
            subpix_criteria()?,
        )?;
        let found: Vec<[f64; 2]> = found
            .iter()
            .map(|p| [f64::from(p.x), f64::from(p.y)])
            .collect();
        let view = GrayView::new(gray)?;
        let samples = self.samples();
        let predicted = self.predict(prior);
        let mut candidates = Vec::new();
        let mut behind = 0;
        for (name, order) in ORDERINGS.iter().zip(self.board.orderings()) {
            // found[n] is board corner order[n]: put them in board order.
            let mut image = vec![[0.0; 2]; found.len()];
            for (n, &k) in order.iter().enumerate() {
                if let (Some(slot), Some(p)) = (image.get_mut(k), found.get(n)) {
                    *slot = *p;
                }
            }
            let ids: Vec<usize> = (0..image.len()).collect();
            let Some((pose, inliers, rms)) = self.solve(&ids, &image, prior)? else {
                continue;
            };
            if !camera_in_front(&pose) {
                behind += 1;
                continue;
            }
            let Some(shade) = self.shade(&view, &pose, &samples) else {
                continue;
            };
            let (score, seen) = self.score(&view, &pose, &shade, &samples);
            candidates.push(Candidate {
                name,
                fix: BoardFix {
                    pose,
                    corners_used: inliers.len(),
                    rms_px: rms,
                    source: PoseSource::Chessboard,
                    corners_px: inliers
                        .iter()
                        .filter_map(|&k| image.get(k).copied())
                        .collect(),
                    corner_ids: inliers,
                    check: None,
                },
                score,
                seen,
                mismatch: mismatch(&found, &order, &predicted),
            });
        }
        candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        let Some(top) = candidates.first().map(|c| c.score) else {
            return miss(
                found.len(),
                None,
                format!(
                    "no ordering of the {} corners found gives a board seen from the front \
                     with its squares dark and light as printed ({behind} put the camera \
                     behind the board)",
                    found.len()
                ),
            );
        };
        // Orderings that score alike are the board's own symmetry: the prior decides.
        let tied = candidates
            .iter()
            .filter(|c| top - c.score < s.min_score_lead)
            .count();
        let chosen = candidates
            .iter()
            .take(tied)
            .enumerate()
            .min_by(|a, b| a.1.mismatch.total_cmp(&b.1.mismatch))
            .map_or(0, |(n, _)| n);
        let runner_up = candidates
            .iter()
            .enumerate()
            .filter(|(n, _)| *n != chosen)
            .map(|(_, c)| RunnerUp {
                hypothesis: format!("the corners {}", c.name),
                score: c.score,
            })
            .next();
        let hypotheses = candidates.len();
        let Some(best) = candidates.into_iter().nth(chosen) else {
            return miss(found.len(), None, "no ordering chosen".into());
        };
        let fix = BoardFix {
            check: Some(PoseCheck {
                hypotheses,
                shift_squares: [0, 0],
                score: best.score,
                samples: best.seen,
                runner_up,
            }),
            ..best.fix
        };
        if fix.corners_used < s.min_corners as usize {
            return miss(
                fix.corners_used,
                Some(fix.rms_px),
                format!(
                    "only {} of the {} corners found agree on one pose (at least \
                     vision.registration.min_corners {} needed)",
                    fix.corners_used,
                    found.len(),
                    s.min_corners
                ),
            );
        }
        if fix.rms_px > s.max_rms_px {
            return miss(
                fix.corners_used,
                Some(fix.rms_px),
                format!(
                    "reprojection RMS {:.2} px is above vision.registration.max_rms_px {} px",
                    fix.rms_px, s.max_rms_px
                ),
            );
        }
        if best.score < s.min_agreement * best.seen.max(1) as f64 {
            return miss(
                fix.corners_used,
                Some(fix.rms_px),
                format!(
                    "the board model agrees with the image on {:.0} of {} samples \
                     (vision.registration.min_agreement is {:.0} %)",
                    best.score,
                    best.seen,
                    100.0 * s.min_agreement
                ),
            );
        }
        Ok(Ok(fix))
    }
}

/// One ordering of the found corners, solved and scored.
struct Candidate {
    name: &'static str,
    fix: BoardFix,
    score: f64,
    seen: usize,
    mismatch: f64,
}

/// Whether the camera sees the board's printed side: the board frame's z (x cross y) points
/// into the board, away from the camera, so the camera sits at negative z. A mirrored
/// ordering solves to the camera behind the board.
pub(super) fn camera_in_front(pose: &BoardPose) -> bool {
    (pose.inverse() * Point3::origin()).z < 0.0
}

/// Mean distance between found points (in OpenCV's order, mapped by `order`) and predictions.
fn mismatch(found: &[[f64; 2]], order: &[usize], predicted: &[[f64; 2]]) -> f64 {
    let mut sum = 0.0;
    for (n, &k) in order.iter().enumerate() {
        match (found.get(n), predicted.get(k)) {
            (Some(f), Some(p)) => sum += (f[0] - p[0]).hypot(f[1] - p[1]),
            _ => return f64::INFINITY,
        }
    }
    if sum.is_finite() { sum } else { f64::INFINITY }
}
