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
    /// For a point inside a square: the square and which of `SQUARE_SAMPLES` it is. A twin
    /// shifted by whole squares sees the same image point as the pose's own sample of the
    /// square that far along, so the twins' squares are read once, on a lattice.
    cell: Option<([i64; 2], usize)>,
}

/// The grey levels under a pose at every square sample of the board grown by `reach` squares
/// on each side: every twin's square samples, each read from the image once.
struct Lattice {
    reach: i64,
    rows: i64,
    greys: Vec<Option<f64>>,
}

impl Lattice {
    fn grey(&self, square: [i64; 2], spot: usize) -> Option<f64> {
        let (a, b) = (square[0] + self.reach, square[1] + self.reach);
        if a < 0 || b < 0 || b >= self.rows {
            return None;
        }
        let at = (a * self.rows + b) as usize * SQUARE_SAMPLES.len() + spot;
        self.greys.get(at).copied().flatten()
    }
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
        let reach = self.settings.twin_shift_squares as i32;
        let scored = self.twin_scores(&view, pose, &shade, &samples, reach);
        let (score, seen) = scored
            .iter()
            .find(|t| t.0 == [0, 0])
            .map_or((0.0, 0), |t| (t.1, t.2));
        let best_twin = scored
            .iter()
            .filter(|t| t.0 != [0, 0])
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|&([i, j], twin, _)| RunnerUp {
                hypothesis: format!("the grid shifted by {i} x {j} squares"),
                score: twin,
            });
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
        let mut scored = self.twin_scores(view, &fix.pose, &shade, &samples, reach);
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
            score += shade.vote(sample.dark, g);
        }
        (score, seen)
    }

    /// `score` of the pose and of each twin shifted by up to `reach` squares each way, as
    /// (shift, score, samples in view). The twins' square samples come from one lattice read
    /// under `pose`; only their paper samples are projected per twin.
    fn twin_scores(
        &self,
        view: &GrayView<'_>,
        pose: &BoardPose,
        shade: &Shade,
        samples: &[Sample],
        reach: i32,
    ) -> Vec<([i32; 2], f64, usize)> {
        let r = i64::from(reach.max(0));
        let (nx, ny) = (
            i64::from(self.board.squares_x),
            i64::from(self.board.squares_y),
        );
        let mut greys = Vec::new();
        for a in -r..nx + r {
            for b in -r..ny + r {
                for spot in 0..SQUARE_SAMPLES.len() {
                    let at = self.square_sample_at(a, b, spot);
                    greys.push(at.and_then(|at| self.grey(view, pose, &at)));
                }
            }
        }
        let lattice = Lattice {
            reach: r,
            rows: ny + 2 * r,
            greys,
        };
        let mut out = Vec::new();
        for i in -reach..=reach {
            for j in -reach..=reach {
                let twin = self.twin(pose, [i, j]);
                let (mut score, mut seen) = (0.0, 0);
                for sample in samples {
                    let g = match sample.cell {
                        Some((square, spot)) => {
                            lattice.grey([square[0] + i64::from(i), square[1] + i64::from(j)], spot)
                        }
                        None => self.grey(view, &twin, &sample.at),
                    };
                    if let Some(g) = g {
                        seen += 1;
                        score += shade.vote(sample.dark, g);
                    }
                }
                out.push(([i, j], score, seen));
            }
        }
        out
    }

    /// Sample `spot` of `SQUARE_SAMPLES` in square (a, b), board frame. Square (a, b) spans
    /// [(a - 1) s, a s] x [(b - 1) s, b s]; (0, 0) is dark.
    fn square_sample_at(&self, a: i64, b: i64, spot: usize) -> Option<Point3<f64>> {
        let s = self.board.square_mm;
        let (dx, dy) = SQUARE_SAMPLES.get(spot)?;
        Some(Point3::new(
            (a as f64 - 0.5 + dx) * s,
            (b as f64 - 0.5 + dy) * s,
            0.0,
        ))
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
                out.extend((0..SQUARE_SAMPLES.len()).filter_map(|spot| {
                    Some(Sample {
                        at: self.square_sample_at(a, b, spot)?,
                        dark: self.board.square_dark(a, b),
                        cell: Some(([a, b], spot)),
                    })
                }));
            }
        }
        let out_by = s / 2.0 + self.settings.paper_sample_mm;
        let paper = |x: f64, y: f64| Sample {
            at: Point3::new(x, y, 0.0),
            dark: false,
            cell: None,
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

impl Shade {
    /// +1 when grey `g` is clearly the printed shade, -1 when clearly the other, else 0.
    fn vote(&self, dark: bool, g: f64) -> f64 {
        let lean = if dark {
            self.threshold - g
        } else {
            g - self.threshold
        };
        if lean >= self.band {
            1.0
        } else if lean <= -self.band {
            -1.0
        } else {
            0.0
        }
    }
}

/// The median of `values` (reordered); `None` when empty.
fn median(values: &mut [f64]) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
    use crate::sim::render::Renderer;
    use crate::sim::world::World;
    use crate::vision::VisionPipeline;
    use nalgebra::{Isometry3, Vector3};

    /// A survey frame with a few cubes, as grey, and its pipeline.
    fn scene(seed: u64) -> (Mat, VisionPipeline) {
        let config = crate::config::shipped();
        let sim = config.sim.clone().unwrap();
        let q = config.poses.survey_deg;
        let servo = servo_command_deg(&config, &q, config.gripper.open_deg);
        let state =
            ArmPhysics::new(ArmModel::from_config(&config, &sim), servo, seed).settle(servo, false);
        let world = World::generate(&config, &sim, 6, seed).unwrap();
        let frame = Renderer::new(&config)
            .unwrap()
            .render(&world, &state, &sim.render, seed);
        let mut gray = Mat::default();
        opencv::imgproc::cvt_color_def(
            &frame.to_mat().unwrap(),
            &mut gray,
            opencv::imgproc::COLOR_BGR2GRAY,
        )
        .unwrap();
        (gray, VisionPipeline::new(&config).unwrap())
    }

    #[test]
    fn the_lattice_scores_every_twin_as_projecting_it_does() {
        for seed in [1, 2] {
            let (gray, mut pipeline) = scene(seed);
            let q = crate::config::shipped().poses.survey_deg;
            let fk = pipeline.fk_pose(&q);
            let found = pipeline.register_empty(&gray, &q).unwrap();
            let r = pipeline.registrar();
            let view = GrayView::new(&gray).unwrap();
            let samples = r.samples();
            // The true pose, the FK prediction and one a few mm off: not only the best case.
            let off = found.map(|f| f.pose).unwrap_or(fk)
                * Isometry3::translation(7.0, -4.0, 0.0)
                * Isometry3::rotation(Vector3::new(0.0, 0.0, 0.02));
            for pose in [fk, off] {
                let shade = r.shade(&view, &pose, &samples).unwrap();
                let cached = r.twin_scores(&view, &pose, &shade, &samples, 2);
                assert_eq!(cached.len(), 25);
                for (shift, score, seen) in cached {
                    let direct = r.score(&view, &r.twin(&pose, shift), &shade, &samples);
                    assert_eq!((score, seen), direct, "seed {seed}, twin {shift:?}");
                }
            }
        }
    }
}
