//! PnP on board points: RANSAC on the undistorted pixels, then Levenberg-Marquardt on the
//! inliers, and their reprojection RMS.

use super::Registrar;
use crate::vision::VisionError;
use crate::vision::geometry::{BoardPose, object_points, pose_from_rt, rt_from_pose};
use crate::vision::subpix::SubpixStop;
use nalgebra::Point3;
use opencv::core::{Point2f, TermCriteria, Vector};

/// RANSAC iterations and confidence.
const RANSAC_ITERATIONS: i32 = 200;
const RANSAC_CONFIDENCE: f64 = 0.999;
/// cornerSubPix stopping rule.
const SUBPIX_ITERATIONS: u32 = 40;
const SUBPIX_EPS: f64 = 1e-3;

impl Registrar<'_> {
    /// PnP on the board corners `ids` (their refined pixels in `image`, distorted): RANSAC,
    /// then LM on the inliers. Returns the pose, the inlier ids and their reprojection RMS.
    pub(super) fn solve(
        &self,
        ids: &[usize],
        image: &[[f64; 2]],
        guess: &BoardPose,
    ) -> Result<Option<(BoardPose, Vec<usize>, f64)>, VisionError> {
        let distorted: Vec<[f64; 2]> = ids.iter().filter_map(|&k| image.get(k).copied()).collect();
        let features = self.board.features();
        let obj: Vec<Point3<f64>> = ids
            .iter()
            .filter_map(|&k| features.get(k).map(|f| f.at))
            .collect();
        Ok(self
            .solve_points(&obj, &distorted, guess)?
            .map(|(pose, keep, rms)| {
                let used = keep.iter().filter_map(|&i| ids.get(i).copied()).collect();
                (pose, used, rms)
            }))
    }

    /// PnP on board points `obj` seen at distorted pixels `distorted` (undistorted to ideal
    /// pixels first): RANSAC, then LM on the inliers. Returns the pose, the inliers' indices
    /// into `obj` and their reprojection RMS (ideal pixels).
    pub(super) fn solve_points(
        &self,
        obj: &[Point3<f64>],
        distorted: &[[f64; 2]],
        guess: &BoardPose,
    ) -> Result<Option<(BoardPose, Vec<usize>, f64)>, VisionError> {
        let ideal = self.intrinsics.undistort_px(distorted)?;
        let obj_cv = object_points(obj);
        let img_cv: Vector<Point2f> = ideal
            .iter()
            .map(|p| Point2f::new(p[0] as f32, p[1] as f32))
            .collect();
        if obj_cv.len() < 4 || obj_cv.len() != img_cv.len() {
            return Ok(None);
        }
        let (mut rvec, mut tvec) = rt_from_pose(guess)?;
        let mut inliers = Vector::<i32>::new();
        let ok = opencv::calib3d::solve_pnp_ransac(
            &obj_cv,
            &img_cv,
            self.intrinsics.k(),
            self.intrinsics.no_dist(),
            &mut rvec,
            &mut tvec,
            false,
            RANSAC_ITERATIONS,
            self.settings.ransac_threshold_px as f32,
            RANSAC_CONFIDENCE,
            &mut inliers,
            opencv::calib3d::SOLVEPNP_IPPE,
        )?;
        if !ok || inliers.len() < 4 {
            return Ok(None);
        }
        let keep: Vec<usize> = inliers
            .iter()
            .filter_map(|i| usize::try_from(i).ok())
            .collect();
        let obj_in = object_points(
            &keep
                .iter()
                .filter_map(|&i| obj.get(i).copied())
                .collect::<Vec<_>>(),
        );
        let img_in: Vector<Point2f> = keep.iter().filter_map(|&i| img_cv.get(i).ok()).collect();
        opencv::calib3d::solve_pnp_refine_lm(
            &obj_in,
            &img_in,
            self.intrinsics.k(),
            self.intrinsics.no_dist(),
            &mut rvec,
            &mut tvec,
            TermCriteria::new(
                opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
                30,
                1e-9,
            )?,
        )?;
        let pose = pose_from_rt(&rvec, &tvec)?;
        let mut sq = 0.0;
        for &i in &keep {
            let (Some(o), Some(p)) = (obj.get(i), ideal.get(i)) else {
                continue;
            };
            let c = pose * o;
            let l = &self.intrinsics.lens;
            let u = l.fx_px * c.x / c.z + l.cx_px;
            let v = l.fy_px * c.y / c.z + l.cy_px;
            sq += (u - p[0]).powi(2) + (v - p[1]).powi(2);
        }
        let rms = (sq / keep.len().max(1) as f64).sqrt();
        Ok(Some((pose, keep, rms)))
    }
}

/// The same stopping rule for our own refinement.
pub(super) fn subpix_stop() -> SubpixStop {
    SubpixStop {
        max_iterations: SUBPIX_ITERATIONS,
        epsilon_px: SUBPIX_EPS,
    }
}

pub(super) fn subpix_criteria() -> Result<TermCriteria, VisionError> {
    Ok(TermCriteria::new(
        opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
        SUBPIX_ITERATIONS as i32,
        SUBPIX_EPS,
    )?)
}
