//! Board registration: the board's pose in the camera from the chessboard's inner corners.
//!
//! Empty board: OpenCV's `findChessboardCorners`. With cubes on the board (most corners still
//! visible, some covered): predict all corners from a prior pose (the last good one, or FK and
//! the camera mount), refine each in a small window, keep those that still look like a saddle
//! of the right polarity, solve PnP with RANSAC, refine, and check the reprojection RMS. Two
//! passes: the first from the prior with a wide window, the second from the first pose.
//!
//! With `[workspace] method = "aruco"`: the four corners of every ArUco marker found on the
//! paper margin, PnP the same way (RANSAC, refinement, the RMS check).

use super::VisionError;
use super::board::BoardModel;
use super::geometry::{BoardPose, Intrinsics, object_points, pose_from_rt, rt_from_pose};
use super::markers::MarkerLayout;
use crate::config::Registration;
use nalgebra::{Point3, Vector3};
use opencv::core::{Mat, Point2f, Size, TermCriteria, Vector};
use opencv::prelude::*;

/// cornerSubPix stopping rule.
const SUBPIX_ITERATIONS: i32 = 40;
const SUBPIX_EPS: f64 = 1e-3;
/// Refinement passes of the tracked method, and the fewest corners an intermediate pose
/// may rest on (a planar pose needs four; two more guard against a degenerate set).
const PASSES: usize = 3;
/// The grid search takes the centre of the positions scoring at least this share of the best.
const PLATEAU_SHARE: f64 = 0.9;
/// A refined corner closer than this to its start point was not refined at all, px.
const GAVE_UP_PX: f64 = 1e-4;
const MIN_POSE_CORNERS: usize = 6;
/// RANSAC iterations and confidence.
const RANSAC_ITERATIONS: i32 = 200;
const RANSAC_CONFIDENCE: f64 = 0.999;

/// How the pose was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// `findChessboardCorners` on an unobstructed board.
    Chessboard,
    /// Predicted corners refined one by one (tolerates occlusion).
    Tracked,
    /// The corners of the ArUco markers on the paper margin.
    Aruco,
}

/// A board pose solved in this frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardFix {
    pub pose: BoardPose,
    pub corners_used: usize,
    pub rms_px: f64,
    pub source: PoseSource,
    /// Refined image corners that were used (distorted pixels), for overlays.
    pub corners_px: Vec<[f64; 2]>,
}

/// Why a frame gave no pose.
#[derive(Debug, Clone, PartialEq)]
pub struct RegistrationMiss {
    pub corners_found: usize,
    pub rms_px: Option<f64>,
    pub reason: String,
}

pub struct Registrar<'a> {
    pub intrinsics: &'a Intrinsics,
    pub board: &'a BoardModel,
    pub settings: &'a Registration,
    /// The ArUco layout (`[workspace.aruco]`), for the marker method.
    pub markers: Option<&'a MarkerLayout>,
    /// Fewest markers the marker method trusts a pose from.
    pub min_markers: usize,
}

impl Registrar<'_> {
    /// The empty-board method: OpenCV finds the whole grid; `prior` only picks which of the
    /// grid's symmetric orderings is the board frame's.
    pub fn find_chessboard(
        &self,
        gray: &Mat,
        prior: &BoardPose,
    ) -> Result<Option<BoardFix>, VisionError> {
        let size = Size::new(self.board.cols as i32, self.board.rows as i32);
        let mut found = Vector::<Point2f>::new();
        let flags = opencv::calib3d::CALIB_CB_ADAPTIVE_THRESH
            | opencv::calib3d::CALIB_CB_NORMALIZE_IMAGE
            | opencv::calib3d::CALIB_CB_FAST_CHECK;
        if !opencv::calib3d::find_chessboard_corners(gray, size, &mut found, flags)? {
            return Ok(None);
        }
        let w = self.settings.fine_window_px as i32;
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
        let predicted = self.predict(prior);
        let Some(order) = self.board.orderings().into_iter().min_by(|a, b| {
            mismatch(&found, a, &predicted).total_cmp(&mismatch(&found, b, &predicted))
        }) else {
            return Ok(None);
        };
        // found[n] is board corner order[n]: put them in board order.
        let mut image = vec![[0.0; 2]; found.len()];
        for (n, &k) in order.iter().enumerate() {
            if let (Some(slot), Some(p)) = (image.get_mut(k), found.get(n)) {
                *slot = *p;
            }
        }
        let ids: Vec<usize> = (0..image.len()).collect();
        let Some((pose, inliers, rms)) = self.solve(&ids, &image, prior)? else {
            return Ok(None);
        };
        Ok(Some(BoardFix {
            pose,
            corners_used: inliers.len(),
            rms_px: rms,
            source: PoseSource::Chessboard,
            corners_px: inliers
                .iter()
                .filter_map(|&k| image.get(k).copied())
                .collect(),
        }))
    }

    /// The occlusion-tolerant method from a prior pose. `search` first shifts the predicted
    /// grid to meet the image (for a prior from FK; a last good pose is close enough).
    pub fn track(
        &self,
        gray: &Mat,
        prior: &BoardPose,
        search: bool,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let s = self.settings;
        let view = GrayView::new(gray)?;
        let shift = if search {
            self.align(&view, prior)
        } else {
            [0.0, 0.0]
        };
        let mut pose = *prior;
        let mut last = None;
        let near = f64::from(s.fine_window_px) + s.ransac_threshold_px;
        for (pass, (window, max_shift)) in [
            (s.coarse_window_px, s.max_shift_px),
            (s.coarse_window_px, s.max_shift_px / 2.0),
            (s.fine_window_px, near),
        ]
        .into_iter()
        .enumerate()
        {
            let offset = if pass == 0 { shift } else { [0.0, 0.0] };
            let (ids, image) =
                self.refine_corners(gray, &view, &pose, offset, window, max_shift)?;
            // Early passes only need enough corners for a better prediction; the last one
            // must meet min_corners.
            let needed = if pass == PASSES - 1 {
                s.min_corners as usize
            } else {
                MIN_POSE_CORNERS
            };
            if ids.len() < needed {
                return Ok(Err(RegistrationMiss {
                    corners_found: ids.len(),
                    rms_px: None,
                    reason: format!(
                        "only {} of {} board corners look like chessboard corners (at least {} needed)",
                        ids.len(),
                        self.board.corner_count(),
                        s.min_corners
                    ),
                }));
            }
            match self.solve(&ids, &image, &pose)? {
                Some((p, inliers, rms)) if inliers.len() >= needed => {
                    pose = p;
                    last = Some((inliers, image, rms));
                }
                other => {
                    return Ok(Err(RegistrationMiss {
                        corners_found: ids.len(),
                        rms_px: other.map(|o| o.2),
                        reason:
                            "the corners do not agree on one board pose (too few RANSAC inliers)"
                                .into(),
                    }));
                }
            }
        }
        let Some((inliers, image, rms)) = last else {
            return Ok(Err(RegistrationMiss {
                corners_found: 0,
                rms_px: None,
                reason: "no refinement pass ran".into(),
            }));
        };
        if rms > s.max_rms_px {
            return Ok(Err(RegistrationMiss {
                corners_found: inliers.len(),
                rms_px: Some(rms),
                reason: format!(
                    "reprojection RMS {rms:.2} px is above vision.registration.max_rms_px {} px",
                    s.max_rms_px
                ),
            }));
        }
        Ok(Ok(BoardFix {
            pose,
            corners_used: inliers.len(),
            rms_px: rms,
            source: PoseSource::Tracked,
            corners_px: inliers
                .iter()
                .filter_map(|&k| image.get(k).copied())
                .collect(),
        }))
    }

    /// Distorted pixels of every inner corner under `pose`.
    pub fn predict(&self, pose: &BoardPose) -> Vec<[f64; 2]> {
        self.board
            .corners()
            .iter()
            .map(|c| {
                self.intrinsics
                    .project(&(pose * c))
                    .unwrap_or([f64::NAN; 2])
            })
            .collect()
    }

    /// Predicted corners refined in a window; returns the ids that pass the checks and, per
    /// board corner id, the refined pixel.
    fn refine_corners(
        &self,
        gray: &Mat,
        view: &GrayView<'_>,
        pose: &BoardPose,
        offset: [f64; 2],
        window: u32,
        max_shift_px: f64,
    ) -> Result<(Vec<usize>, Vec<[f64; 2]>), VisionError> {
        let (w, h) = (f64::from(gray.cols()), f64::from(gray.rows()));
        let margin = f64::from(window) + 2.0;
        let predicted: Vec<[f64; 2]> = self
            .predict(pose)
            .into_iter()
            .map(|p| [p[0] + offset[0], p[1] + offset[1]])
            .collect();
        let inside: Vec<(usize, [f64; 2])> = predicted
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, [u, v])| {
                u.is_finite()
                    && v.is_finite()
                    && (margin..w - margin).contains(&u)
                    && (margin..h - margin).contains(&v)
            })
            .collect();
        let mut pts: Vector<Point2f> = inside
            .iter()
            .map(|&(_, [u, v])| Point2f::new(u as f32, v as f32))
            .collect();
        let mut image = predicted.clone();
        if pts.is_empty() {
            return Ok((Vec::new(), image));
        }
        let win = window as i32;
        opencv::imgproc::corner_sub_pix(
            gray,
            &mut pts,
            Size::new(win, win),
            Size::new(-1, -1),
            subpix_criteria()?,
        )?;
        let diagonals = self.diagonals(pose, self.settings.saddle_offset_squares);
        let mut ids = Vec::new();
        for (n, &(k, [pu, pv])) in inside.iter().enumerate() {
            let p = pts.get(n)?;
            let refined = [f64::from(p.x), f64::from(p.y)];
            let shift = (refined[0] - pu).hypot(refined[1] - pv);
            let contrast = match diagonals.get(k) {
                Some(Some(d)) => contrast_at(view, d, self.board.plus_diagonal_dark(k), refined),
                _ => f64::NEG_INFINITY,
            };
            // cornerSubPix hands back its start point when it runs off its window: that is a
            // failed refinement, not a perfect prediction.
            let gave_up = shift < GAVE_UP_PX;
            if !gave_up
                && shift <= max_shift_px
                && contrast >= self.settings.saddle_min_contrast
                && let Some(slot) = image.get_mut(k)
            {
                *slot = refined;
                ids.push(k);
            }
        }
        Ok((ids, image))
    }

    /// Diagonal sample offsets (px) of every corner under `pose`: (+x+y, -x-y, +x-y, -x+y) at
    /// `saddle_offset_squares` of a square, relative to the corner's own projection.
    fn diagonals(&self, pose: &BoardPose, squares: f64) -> Vec<Option<[[f64; 2]; 4]>> {
        let d = squares * self.board.square_mm;
        (0..self.board.corner_count())
            .map(|k| {
                let c = self.board.corner(k);
                let centre = self.intrinsics.project(&(pose * c))?;
                let mut out = [[0.0; 2]; 4];
                for (slot, (sx, sy)) in
                    out.iter_mut()
                        .zip([(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)])
                {
                    let q = c + Vector3::new(sx * d, sy * d, 0.0);
                    let px = self.intrinsics.project(&(pose * q))?;
                    *slot = [px[0] - centre[0], px[1] - centre[1]];
                }
                Some(out)
            })
            .collect()
    }

    /// The image shift of the predicted grid that best matches saddles of the right polarity:
    /// widens the capture range beyond the refinement window when the prior is off (bias,
    /// sag). A coarse grid over `search_radius_px`, then single pixels around the best.
    fn align(&self, view: &GrayView<'_>, pose: &BoardPose) -> [f64; 2] {
        let predicted = self.predict(pose);
        let share = self.settings.saddle_offset_squares;
        let corners = |squares: f64| -> Vec<AlignCorner> {
            let diagonals = self.diagonals(pose, squares);
            (0..predicted.len())
                .filter_map(|k| {
                    let d = (*diagonals.get(k)?)?;
                    Some((*predicted.get(k)?, d, self.board.plus_diagonal_dark(k)))
                })
                .collect()
        };
        let clip = 2.0 * self.settings.saddle_min_contrast;
        let score = |set: &[AlignCorner], du: f64, dv: f64| -> f64 {
            set.iter()
                .map(|(p, d, dark)| {
                    let c = contrast_at(view, d, *dark, [p[0] + du, p[1] + dv]);
                    if c.is_finite() {
                        c.clamp(-clip, clip)
                    } else {
                        0.0
                    }
                })
                .sum()
        };
        // Coarse: the saddle check's samples, whose score stays high over a wide plateau
        // (every sample inside its square), so a coarse step cannot jump over it.
        let wide = corners(share);
        let step = self.settings.search_step_px.max(1.0);
        let n = (self.settings.search_radius_px / step).ceil() as i64;
        let mut grid = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let (du, dv) = (i as f64 * step, j as f64 * step);
                grid.push((score(&wide, du, dv), du, dv));
            }
        }
        let Some(&(top, bu, bv)) = grid.iter().max_by(|a, b| a.0.total_cmp(&b.0)) else {
            return [0.0, 0.0];
        };
        // The score is flat while every sample stays inside its square: take the centre of
        // the near-best positions around the best (within the plateau's reach), not an edge.
        let reach = predicted
            .get(1)
            .zip(predicted.first())
            .map_or(step, |(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) * share)
            + step;
        let plateau: Vec<&(f64, f64, f64)> = grid
            .iter()
            .filter(|g| g.0 >= PLATEAU_SHARE * top && (g.1 - bu).hypot(g.2 - bv) <= reach)
            .collect();
        let count = plateau.len().max(1) as f64;
        [
            plateau.iter().map(|g| g.1).sum::<f64>() / count,
            plateau.iter().map(|g| g.2).sum::<f64>() / count,
        ]
    }

    /// PnP on the board corners `ids` (their refined pixels in `image`, distorted): RANSAC,
    /// then LM on the inliers. Returns the pose, the inlier ids and their reprojection RMS.
    fn solve(
        &self,
        ids: &[usize],
        image: &[[f64; 2]],
        guess: &BoardPose,
    ) -> Result<Option<(BoardPose, Vec<usize>, f64)>, VisionError> {
        let distorted: Vec<[f64; 2]> = ids.iter().filter_map(|&k| image.get(k).copied()).collect();
        let obj: Vec<Point3<f64>> = ids.iter().map(|&k| self.board.corner(k)).collect();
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
    fn solve_points(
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
            let u = self.intrinsics.fx_px * c.x / c.z + self.intrinsics.cx_px;
            let v = self.intrinsics.fy_px * c.y / c.z + self.intrinsics.cy_px;
            sq += (u - p[0]).powi(2) + (v - p[1]).powi(2);
        }
        let rms = (sq / keep.len().max(1) as f64).sqrt();
        Ok(Some((pose, keep, rms)))
    }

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
        }))
    }
}

fn subpix_criteria() -> Result<TermCriteria, VisionError> {
    Ok(TermCriteria::new(
        opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
        SUBPIX_ITERATIONS,
        SUBPIX_EPS,
    )?)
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

/// A corner in the grid search: predicted pixel, diagonal offsets, whether +x+y is dark.
type AlignCorner = ([f64; 2], [[f64; 2]; 4], bool);

/// A grey image as bytes, for fast sampling.
struct GrayView<'a> {
    bytes: &'a [u8],
    width: i64,
    height: i64,
}

impl<'a> GrayView<'a> {
    fn new(gray: &'a Mat) -> Result<Self, VisionError> {
        if !gray.is_continuous() || gray.typ() != opencv::core::CV_8UC1 {
            return Err(VisionError::Frame(
                "registration needs a continuous 8-bit grey image".into(),
            ));
        }
        Ok(GrayView {
            bytes: gray.data_bytes()?,
            width: i64::from(gray.cols()),
            height: i64::from(gray.rows()),
        })
    }

    /// Mean of the 3 x 3 patch around (u, v); `None` outside the image.
    fn mean3(&self, u: f64, v: f64) -> Option<f64> {
        let (cu, cv) = (u.round() as i64, v.round() as i64);
        if cu < 1 || cv < 1 || cu >= self.width - 1 || cv >= self.height - 1 {
            return None;
        }
        let mut sum = 0u32;
        for dv in -1..=1 {
            let row = ((cv + dv) * self.width + cu - 1) as usize;
            for b in self.bytes.get(row..row + 3)? {
                sum += u32::from(*b);
            }
        }
        Some(f64::from(sum) / 9.0)
    }
}

/// Saddle contrast at `at` with diagonal offsets `d` (+x+y, -x-y, +x-y, -x+y).
fn contrast_at(view: &GrayView<'_>, d: &[[f64; 2]; 4], plus_dark: bool, at: [f64; 2]) -> f64 {
    let mut s = [0.0; 4];
    for (slot, o) in s.iter_mut().zip(d) {
        match view.mean3(at[0] + o[0], at[1] + o[1]) {
            Some(v) => *slot = v,
            None => return f64::NEG_INFINITY,
        }
    }
    let (dark, light) = if plus_dark {
        ([s[0], s[1]], [s[2], s[3]])
    } else {
        ([s[2], s[3]], [s[0], s[1]])
    };
    light[0].min(light[1]) - dark[0].max(dark[1])
}
