//! The occlusion-tolerant method: every corner predicted from a prior pose, refined in a small
//! window and kept when it still looks like a saddle of the right polarity; PnP on the
//! survivors, in passes that narrow the window.

use super::board_check::Judged;
use super::gray_view::{GrayView, contrast_at};
use super::solve::{subpix_criteria, subpix_stop};
use super::{BoardFix, MIN_POSE_CORNERS, PoseSource, Registrar, RegistrationMiss};
use crate::vision::VisionError;
use crate::vision::geometry::BoardPose;
use crate::vision::subpix::SubpixWindow;
use opencv::core::{Mat, Point2f, Size, Vector};
use opencv::prelude::*;

/// The grid search takes the centre of the positions scoring at least this share of the best,
/// within this many squares of it (the board model's samples sit a quarter square inside
/// their squares, so its score is flat that far).
const PLATEAU_SHARE: f64 = 0.9;
const PLATEAU_REACH_SQUARES: f64 = 0.25;
/// A refined corner closer than this to its start point was not refined at all, px.
const GAVE_UP_PX: f64 = 1e-4;

/// One refinement pass: the grid's image offset, the window, how far a corner may move, and
/// the fewest corners the pass's pose may rest on; where to start refining a feature instead
/// of its prediction (by feature id; empty: every prediction).
struct Pass {
    offset: [f64; 2],
    window: u32,
    max_shift: f64,
    needed: usize,
    starts: Vec<Option<[f64; 2]>>,
}

impl Registrar<'_> {
    /// The occlusion-tolerant method from a prior pose. `search` first shifts the predicted
    /// grid to meet the image (for a prior from FK; a last good pose is close enough). The
    /// pose is then judged against the whole board: when a twin shifted by whole squares fits
    /// the squares and the paper better, the corners are refined again from the twin.
    pub fn track(
        &self,
        gray: &Mat,
        prior: &BoardPose,
        search: bool,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let s = self.settings;
        let view = GrayView::new(gray)?;
        let last = self.fine_pass();
        let shift = if search {
            self.align(&view, prior)
        } else {
            [0.0, 0.0]
        };
        let mut pose = *prior;
        for (pass, (window, max_shift)) in [
            (s.coarse_window_px, s.max_shift_px),
            (s.coarse_window_px, s.max_shift_px / 2.0),
        ]
        .into_iter()
        .enumerate()
        {
            let offset = if pass == 0 { shift } else { [0.0, 0.0] };
            let step = Pass {
                offset,
                window,
                max_shift,
                needed: MIN_POSE_CORNERS,
                starts: Vec::new(),
            };
            match self.pass(gray, &view, &pose, &step)? {
                Ok(fix) => pose = fix.pose,
                Err(miss) => return Ok(Err(miss)),
            }
        }
        match self.pass(gray, &view, &pose, &last)? {
            Ok(fix) => self.finish(gray, &view, fix, &last),
            Err(miss) => Ok(Err(miss)),
        }
    }

    /// A last good pose refined by the fine pass alone (a quarter of the coarse passes' cost):
    /// with the arm back where it was the pose is within a pixel or two. `None` when the pass
    /// cannot settle it (a poor RMS, a refused judgement) or when the refined pose moves a
    /// board feature more than `fine_first_max_move_px` from where the prior put it: the
    /// prior was off by more than the fine window captures well, and `track` does better.
    pub fn refine_close(
        &self,
        gray: &Mat,
        prior: &BoardPose,
    ) -> Result<Option<BoardFix>, VisionError> {
        self.refine_close_from(gray, prior, &[])
    }

    /// `refine_close` with each of `corners` (feature id, pixel: where the prior's own
    /// refinement found it) starting its refinement there: in a like frame a small fraction
    /// of a pixel from where it converges, where its prediction is off by the pose's residual
    /// (several iterations more each). The others start at their predictions.
    pub fn refine_close_from(
        &self,
        gray: &Mat,
        prior: &BoardPose,
        corners: &[(usize, [f64; 2])],
    ) -> Result<Option<BoardFix>, VisionError> {
        let view = GrayView::new(gray)?;
        let last = self.fine_pass();
        let mut starts = vec![None; self.board.features().len()];
        for &(k, px) in corners {
            if let Some(slot) = starts.get_mut(k) {
                *slot = Some(px);
            }
        }
        let first = Pass {
            starts,
            ..self.fine_pass()
        };
        let Ok(fix) = self.pass(gray, &view, prior, &first)? else {
            return Ok(None);
        };
        let Ok(fix) = self.finish(gray, &view, fix, &last)? else {
            return Ok(None);
        };
        let features = self.board.features();
        let moved = self
            .predict_features(prior, &features)
            .iter()
            .zip(self.predict_features(&fix.pose, &features))
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max);
        Ok((moved <= self.settings.fine_first_max_move_px).then_some(fix))
    }

    /// The last pass: the fine window, corners near their prediction, `min_corners` needed.
    fn fine_pass(&self) -> Pass {
        let s = self.settings;
        Pass {
            offset: [0.0, 0.0],
            window: s.fine_window_px,
            max_shift: f64::from(s.fine_window_px) + s.ransac_threshold_px,
            needed: s.min_corners as usize,
            starts: Vec::new(),
        }
    }

    /// A fine pass's pose judged against the whole board (refined again from a twin that
    /// leads), and its RMS checked.
    fn finish(
        &self,
        gray: &Mat,
        view: &GrayView<'_>,
        fix: BoardFix,
        last: &Pass,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let s = self.settings;
        let fix = match self.judge(view, fix) {
            Judged::Kept(fix) => fix,
            Judged::Refused(miss) => return Ok(Err(miss)),
            Judged::Shifted(twin) => {
                let again = match self.pass(gray, view, &twin, last)? {
                    Ok(fix) => fix,
                    Err(miss) => return Ok(Err(miss)),
                };
                match self.judge(view, again) {
                    Judged::Kept(fix) => fix,
                    Judged::Refused(miss) => return Ok(Err(miss)),
                    Judged::Shifted(_) => {
                        return Ok(Err(RegistrationMiss {
                            corners_found: 0,
                            rms_px: None,
                            reason: "the board model keeps moving the grid by whole squares: \
                                     no pose agrees with the squares and the paper around them"
                                .into(),
                        }));
                    }
                }
            }
        };
        if fix.rms_px > s.max_rms_px {
            return Ok(Err(RegistrationMiss {
                corners_found: fix.corners_used,
                rms_px: Some(fix.rms_px),
                reason: format!(
                    "reprojection RMS {:.2} px is above vision.registration.max_rms_px {} px",
                    fix.rms_px, s.max_rms_px
                ),
            }));
        }
        Ok(Ok(fix))
    }

    /// One refinement pass from `pose`: the corners refined, PnP on the survivors; a miss
    /// when fewer than `step.needed` survive or agree.
    fn pass(
        &self,
        gray: &Mat,
        view: &GrayView<'_>,
        pose: &BoardPose,
        step: &Pass,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let (ids, image) = self.refine_corners(gray, view, pose, step)?;
        if ids.len() < step.needed {
            return Ok(Err(RegistrationMiss {
                corners_found: ids.len(),
                rms_px: None,
                reason: format!(
                    "only {} of {} board corners (inner and rim) look like chessboard corners (at least {} needed)",
                    ids.len(),
                    self.board.features().len(),
                    step.needed.max(self.settings.min_corners as usize)
                ),
            }));
        }
        match self.solve(&ids, &image, pose)? {
            Some((pose, inliers, rms)) if inliers.len() >= step.needed => Ok(Ok(BoardFix {
                pose,
                corners_used: inliers.len(),
                rms_px: rms,
                source: PoseSource::Tracked,
                corners_px: inliers
                    .iter()
                    .filter_map(|&k| image.get(k).copied())
                    .collect(),
                corner_ids: inliers,
                check: None,
            })),
            other => Ok(Err(RegistrationMiss {
                corners_found: ids.len(),
                rms_px: other.map(|o| o.2),
                reason: "the corners do not agree on one board pose (too few RANSAC inliers)"
                    .into(),
            })),
        }
    }

    /// Predicted features (inner corners and the rim's) refined in the pass's window, from
    /// the pass's start points where it has them; returns the ids that pass the checks and,
    /// per feature id, the refined pixel.
    fn refine_corners(
        &self,
        gray: &Mat,
        view: &GrayView<'_>,
        pose: &BoardPose,
        step: &Pass,
    ) -> Result<(Vec<usize>, Vec<[f64; 2]>), VisionError> {
        let (offset, window, max_shift_px) = (step.offset, step.window, step.max_shift);
        let (w, h) = (f64::from(gray.cols()), f64::from(gray.rows()));
        let margin = f64::from(window) + 2.0;
        let features = self.board.features();
        let predicted: Vec<[f64; 2]> = self
            .predict_features(pose, &features)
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
        let starts: Vec<Start> = inside
            .iter()
            .map(|&(k, p)| match step.starts.get(k).copied().flatten() {
                Some(found) => Start::Found(found),
                None => Start::Predicted(p),
            })
            .collect();
        let mut image = predicted.clone();
        if inside.is_empty() {
            return Ok((Vec::new(), image));
        }
        let pts = refine_all(gray, view, &starts, window)?;
        let diagonals = self.diagonals(pose, &features, self.settings.saddle_offset_squares);
        let mut ids = Vec::new();
        for (&(k, [pu, pv]), &(p, gave_up)) in inside.iter().zip(&pts) {
            let refined = [f64::from(p[0]), f64::from(p[1])];
            let shift = (refined[0] - pu).hypot(refined[1] - pv);
            let contrast = match (diagonals.get(k), features.get(k)) {
                (Some(Some(d)), Some(f)) => contrast_at(view, d, &f.dark, refined),
                _ => f64::NEG_INFINITY,
            };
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

    /// The image shift of the predicted board that best matches the image: widens the
    /// capture range beyond the refinement window when the prior is off (bias, sag). Judged
    /// by the whole board model (every square's shade and the paper around them: a crowded
    /// board still shows most of it), over a coarse grid of `search_step_px` within
    /// `search_radius_px`.
    fn align(&self, view: &GrayView<'_>, pose: &BoardPose) -> [f64; 2] {
        let samples: Vec<([f64; 2], bool)> = self
            .samples()
            .iter()
            .filter_map(|s| Some((self.intrinsics.project(&(pose * s.at))?, s.dark)))
            .collect();
        // Light minus dark mean: high where the squares meet their printed shades, negative a
        // square off (the polarity flips), and flat while every sample stays in its square.
        let score = |du: f64, dv: f64| -> f64 {
            let (mut light, mut nl, mut dark, mut nd) = (0.0, 0u32, 0.0, 0u32);
            for ([u, v], is_dark) in &samples {
                if let Some(g) = view.mean3(u + du, v + dv) {
                    if *is_dark {
                        dark += g;
                        nd += 1;
                    } else {
                        light += g;
                        nl += 1;
                    }
                }
            }
            if nl == 0 || nd == 0 {
                return f64::NEG_INFINITY;
            }
            light / f64::from(nl) - dark / f64::from(nd)
        };
        let step = self.settings.search_step_px.max(1.0);
        let n = (self.settings.search_radius_px / step).ceil() as i64;
        let mut grid = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let (du, dv) = (i as f64 * step, j as f64 * step);
                grid.push((score(du, dv), du, dv));
            }
        }
        let Some(&(top, bu, bv)) = grid.iter().max_by(|a, b| a.0.total_cmp(&b.0)) else {
            return [0.0, 0.0];
        };
        // The score is flat while every sample stays inside its square: take the centre of
        // the near-best positions around the best (within a quarter square), not an edge.
        let predicted = self.predict(pose);
        let reach = predicted
            .get(1)
            .zip(predicted.first())
            .map_or(step, |(a, b)| {
                (a[0] - b[0]).hypot(a[1] - b[1]) * PLATEAU_REACH_SQUARES
            })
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
}

/// Where a feature's refinement starts: its prediction, or where the last pose's refinement
/// found it.
#[derive(Debug, Clone, Copy)]
enum Start {
    Predicted([f64; 2]),
    Found([f64; 2]),
}

/// Each start point refined in a window of `window` px each side: our own refinement
/// (OpenCV's, bit for bit), OpenCV's for a point whose patch reaches the image's edge. With
/// each point, whether its refinement gave up. On the calling thread: some 60 corners of a few
/// iterations each are too little work to wait for another thread.
fn refine_all(
    gray: &Mat,
    view: &GrayView<'_>,
    starts: &[Start],
    window: u32,
) -> Result<Vec<([f32; 2], bool)>, VisionError> {
    let (stop, criteria) = (subpix_stop(), subpix_criteria()?);
    let bytes = view.bytes();
    let mut refiner = SubpixWindow::new(window as usize);
    let refined = starts.iter().map(|&start| {
        let [u, v] = match start {
            Start::Predicted(p) | Start::Found(p) => p,
        };
        let at = [u as f32, v as f32];
        (start, at, refiner.refine_outcome(&bytes, at, stop))
    });
    let mut out = Vec::with_capacity(starts.len());
    for (start, at, refined) in refined {
        let (p, stepped) = match refined {
            Some(outcome) => outcome,
            None => {
                let mut one = Vector::<Point2f>::new();
                one.push(Point2f::new(at[0], at[1]));
                let win = window as i32;
                opencv::imgproc::corner_sub_pix(
                    gray,
                    &mut one,
                    Size::new(win, win),
                    Size::new(-1, -1),
                    criteria,
                )?;
                let p = one.get(0)?;
                let moved = f64::from(p.x - at[0]).hypot(f64::from(p.y - at[1]));
                ([p.x, p.y], moved >= GAVE_UP_PX)
            }
        };
        // cornerSubPix hands back its start point when it runs off its window: that is a
        // failed refinement, not a perfect prediction. From a point found in the last frame
        // a converged corner may move by less than that: there only a refinement that took
        // no step or ran off its window gave up.
        let gave_up = match start {
            Start::Predicted([u, v]) => {
                (f64::from(p[0]) - u).hypot(f64::from(p[1]) - v) < GAVE_UP_PX
            }
            Start::Found(_) => !stepped,
        };
        out.push((p, gave_up));
    }
    Ok(out)
}
