//! The whole board as a model of the image. A chessboard's inner corners repeat every square:
//! a grid shifted by two squares (or one diagonally, which keeps the polarity) fits the
//! saddles as well as the true one, with an RMS just as small. Only the board's edges tell the
//! twins apart: the paper around the squares and the squares at the border. So a pose is
//! judged by every square's printed shade and the paper around them, against its twins shifted
//! by whole squares; it is kept only when it leads them clearly, and refused when a twin
//! scores alike (the edges out of view or covered), never picked by chance.

use super::chessboard::camera_in_front;
use super::gray_view::GrayView;
use super::{BoardFix, Registrar, RegistrationMiss};
use crate::vision::VisionError;
use crate::vision::geometry::BoardPose;
use nalgebra::{Point3, Translation3};
use opencv::core::Mat;

/// Where a square is sampled, in squares from its centre: the centre and four points towards
/// its corners (several votes per square, so one speck of noise or a cube's edge decides
/// little).
const SQUARE_SAMPLES: [(f64, f64); 5] = [
    (0.0, 0.0),
    (0.25, 0.25),
    (-0.25, 0.25),
    (0.25, -0.25),
    (-0.25, -0.25),
];
/// Where the paper beside an edge square is sampled, in squares along the edge from the
/// square's middle.
const PAPER_SAMPLES: [f64; 2] = [-0.25, 0.25];
/// A sample votes only when it is this share of the dark-to-light gap past the threshold.
const VOTE_BAND: f64 = 0.25;

/// The best other hypothesis of a judged pose.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunnerUp {
    /// What it is: the grid shifted by whole squares, or another ordering of the corners.
    pub hypothesis: String,
    /// Its score: samples that agree minus samples that disagree.
    pub score: f64,
}

/// How the whole board judged a pose.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseCheck {
    /// Hypotheses scored: the pose and its twins shifted by whole squares.
    pub hypotheses: usize,
    /// The shift applied to the solved pose to reach the chosen one, squares (0, 0: as solved).
    pub shift_squares: [i32; 2],
    /// The chosen pose's score: samples that agree minus samples that disagree.
    pub score: f64,
    /// Samples of the chosen pose in view.
    pub samples: usize,
    /// The best other hypothesis.
    pub runner_up: Option<RunnerUp>,
}

impl std::fmt::Display for PoseCheck {
    /// One line: how many hypotheses, the chosen one's score and the runner-up's.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pose chosen from {} hypotheses: score {:.0} of {} samples; ",
            self.hypotheses, self.score, self.samples
        )?;
        match &self.runner_up {
            Some(r) => write!(f, "runner-up {}: {:.0}", r.hypothesis, r.score),
            None => write!(f, "no other hypothesis"),
        }
    }
}

/// What the judgement makes of a solved pose.
pub(super) enum Judged {
    /// The pose leads its twins: kept, with the check.
    Kept(BoardFix),
    /// A twin leads clearly: refine again from it.
    Shifted(BoardPose),
    /// Ambiguous, or the board model does not fit the image: refused with the reason.
    Refused(RegistrationMiss),
}

/// A board-frame point and its printed shade.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sample {
    pub(super) at: Point3<f64>,
    pub(super) dark: bool,
}

/// The grey level between the board's dark and light squares, and half the gap between them.
#[derive(Debug, Clone, Copy)]
pub(super) struct Shade {
    threshold: f64,
    band: f64,
}

impl Registrar<'_> {
    /// Whether an earlier pose still fits this frame (the arm back where it was, the board
    /// not moved): the board model must agree with the image as much as a fresh pose's must,
    /// and no twin shifted by whole squares may score better. A check, not a choice: a
    /// crowded board may hide the rim that would tell the twins apart, and the earlier pose
    /// was chosen when it did not. The reason when it does not fit.
    pub fn verify(
        &self,
        gray: &Mat,
        pose: &BoardPose,
    ) -> Result<Result<PoseCheck, String>, VisionError> {
        let view = GrayView::new(gray)?;
        let samples = self.samples();
        let Some(shade) = self.shade(&view, pose, &samples) else {
            return Ok(Err(
                "its squares are not dark and light in this frame".into()
            ));
        };
        let (score, seen) = self.score(&view, pose, &shade, &samples);
        let reach = self.settings.twin_shift_squares as i32;
        let mut best_twin: Option<RunnerUp> = None;
        for i in -reach..=reach {
            for j in -reach..=reach {
                if [i, j] == [0, 0] {
                    continue;
                }
                let (twin, _) = self.score(&view, &self.twin(pose, [i, j]), &shade, &samples);
                if best_twin.as_ref().is_none_or(|b| twin > b.score) {
                    best_twin = Some(RunnerUp {
                        hypothesis: format!("the grid shifted by {i} x {j} squares"),
                        score: twin,
                    });
                }
            }
        }
        let agreement = score / seen.max(1) as f64;
        if agreement < self.settings.min_agreement {
            return Ok(Err(format!(
                "the board model agrees with the image on {:.0} % of {seen} samples",
                100.0 * agreement
            )));
        }
        if let Some(b) = &best_twin
            && b.score > score
        {
            return Ok(Err(format!(
                "{} scores better ({:.0} against {score:.0})",
                b.hypothesis, b.score
            )));
        }
        Ok(Ok(PoseCheck {
            hypotheses: 1 + best_twin
                .as_ref()
                .map_or(0, |_| (2 * reach + 1).pow(2) as usize - 1),
            shift_squares: [0, 0],
            score,
            samples: seen,
            runner_up: best_twin,
        }))
    }

    /// Judges `fix` against its twins shifted by up to `vision.registration.twin_shift_squares`
    /// in each direction.
    pub(super) fn judge(&self, view: &GrayView<'_>, fix: BoardFix) -> Judged {
        let s = self.settings;
        let refuse = |reason: String| {
            Judged::Refused(RegistrationMiss {
                corners_found: fix.corners_used,
                rms_px: Some(fix.rms_px),
                reason,
            })
        };
        if !camera_in_front(&fix.pose) {
            return refuse("the pose puts the camera behind the board".into());
        }
        let samples = self.samples();
        let Some(shade) = self.shade(view, &fix.pose, &samples) else {
            return refuse(format!(
                "the squares under the pose are not dark and light (less than \
                 vision.registration.saddle_min_contrast {} grey levels apart)",
                s.saddle_min_contrast
            ));
        };
        let reach = s.twin_shift_squares as i32;
        let mut scored = Vec::new();
        for i in -reach..=reach {
            for j in -reach..=reach {
                let twin = self.twin(&fix.pose, [i, j]);
                let (score, seen) = self.score(view, &twin, &shade, &samples);
                scored.push(([i, j], score, seen));
            }
        }
        scored.sort_by(|a, b| b.1.total_cmp(&a.1));
        let Some(&(best, score, samples)) = scored.first() else {
            return refuse("no hypothesis to judge".into());
        };
        let runner_up = scored.get(1).map(|&(shift, score, _)| {
            let rel = [shift[0] - best[0], shift[1] - best[1]];
            (
                rel,
                RunnerUp {
                    hypothesis: format!("the grid shifted by {} x {} squares", rel[0], rel[1]),
                    score,
                },
            )
        });
        let check = PoseCheck {
            hypotheses: scored.len(),
            shift_squares: best,
            score,
            samples,
            runner_up: runner_up.clone().map(|r| r.1),
        };
        if let Some((rel, r)) = runner_up
            && score - r.score < s.min_score_lead
        {
            return refuse(format!(
                "ambiguous board pose: the grid shifted by {} x {} squares scores alike \
                 ({:.0} against {:.0} of {samples} samples; a lead of \
                 vision.registration.min_score_lead {} is needed): the board's edges are out \
                 of view or covered",
                rel[0], rel[1], score, r.score, s.min_score_lead
            ));
        }
        let agreement = score / samples.max(1) as f64;
        if agreement < s.min_agreement {
            return refuse(format!(
                "the board model agrees with the image on {:.0} % of {samples} samples \
                 (vision.registration.min_agreement is {:.0} %)",
                100.0 * agreement,
                100.0 * s.min_agreement
            ));
        }
        if best != [0, 0] {
            return Judged::Shifted(self.twin(&fix.pose, best));
        }
        Judged::Kept(BoardFix {
            check: Some(check),
            ..fix
        })
    }

    /// The dark-to-light threshold of the squares under `pose`; `None` when they do not stand
    /// apart by `saddle_min_contrast`.
    pub(super) fn shade(
        &self,
        view: &GrayView<'_>,
        pose: &BoardPose,
        samples: &[Sample],
    ) -> Option<Shade> {
        let (mut dark, mut light) = (Vec::new(), Vec::new());
        for sample in samples.iter().filter(|s| self.on_squares(s)) {
            if let Some(g) = self.grey(view, pose, &sample.at) {
                if sample.dark {
                    dark.push(g);
                } else {
                    light.push(g);
                }
            }
        }
        let (d, l) = (median(&mut dark)?, median(&mut light)?);
        (l - d >= self.settings.saddle_min_contrast).then_some(Shade {
            threshold: (d + l) / 2.0,
            band: VOTE_BAND * (l - d),
        })
    }

    /// Samples that agree minus samples that disagree under `pose`, and how many were in view.
    pub(super) fn score(
        &self,
        view: &GrayView<'_>,
        pose: &BoardPose,
        shade: &Shade,
        samples: &[Sample],
    ) -> (f64, usize) {
        let (mut score, mut seen) = (0.0, 0);
        for sample in samples {
            let Some(g) = self.grey(view, pose, &sample.at) else {
                continue;
            };
            seen += 1;
            let lean = if sample.dark {
                shade.threshold - g
            } else {
                g - shade.threshold
            };
            if lean >= shade.band {
                score += 1.0;
            } else if lean <= -shade.band {
                score -= 1.0;
            }
        }
        (score, seen)
    }

    /// `pose` with the board moved by whole squares along its own x and y.
    fn twin(&self, pose: &BoardPose, shift: [i32; 2]) -> BoardPose {
        let s = self.board.square_mm;
        pose * Translation3::new(f64::from(shift[0]) * s, f64::from(shift[1]) * s, 0.0)
    }

    /// The grey level around where `at` (board frame) appears under `pose`.
    fn grey(&self, view: &GrayView<'_>, pose: &BoardPose, at: &Point3<f64>) -> Option<f64> {
        let [u, v] = self.intrinsics.project(&(pose * at))?;
        view.mean3(u, v)
    }

    fn on_squares(&self, sample: &Sample) -> bool {
        self.board.contains_board_xy(sample.at.x, sample.at.y)
    }

    /// Every sample of the board model: points in every square with its printed shade, and
    /// points on the paper `paper_sample_mm` outside each edge square (light).
    pub(super) fn samples(&self) -> Vec<Sample> {
        let s = self.board.square_mm;
        let (nx, ny) = (
            i64::from(self.board.squares_x),
            i64::from(self.board.squares_y),
        );
        // Square (a, b) spans [(a - 1) s, a s] x [(b - 1) s, b s] (`BoardGeometry`'s numbering).
        let centre = |a: i64, b: i64| ((a as f64 - 0.5) * s, (b as f64 - 0.5) * s);
        let mut out = Vec::new();
        for a in 0..nx {
            for b in 0..ny {
                let (cx, cy) = centre(a, b);
                out.extend(SQUARE_SAMPLES.iter().map(|(dx, dy)| Sample {
                    at: Point3::new(cx + dx * s, cy + dy * s, 0.0),
                    dark: self.board.square_dark(a, b),
                }));
            }
        }
        let out_by = s / 2.0 + self.settings.paper_sample_mm;
        let paper = |x: f64, y: f64| Sample {
            at: Point3::new(x, y, 0.0),
            dark: false,
        };
        for a in 0..nx {
            let (cx, _) = centre(a, 0);
            let (_, low) = centre(a, 0);
            let (_, high) = centre(a, ny - 1);
            for t in PAPER_SAMPLES {
                out.push(paper(cx + t * s, low - out_by));
                out.push(paper(cx + t * s, high + out_by));
            }
        }
        for b in 0..ny {
            let (_, cy) = centre(0, b);
            let (left, _) = centre(0, b);
            let (right, _) = centre(nx - 1, b);
            for t in PAPER_SAMPLES {
                out.push(paper(left - out_by, cy + t * s));
                out.push(paper(right + out_by, cy + t * s));
            }
        }
        out
    }
}

/// The median of `values` (reordered); `None` when empty.
fn median(values: &mut [f64]) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied()
}
