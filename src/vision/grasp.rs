//! The grasp check at the lift pose: does the jaws' grip hold the cube aimed at?
//!
//! It knows what to expect ([`JawView`]): where a held cube of `vision.cube_size_mm` appears
//! between the jaws for the commanded joints (the wrist roll turns it), within the offsets the
//! jaws allow, and what of it the fingers hide. One colour class must fill at least
//! `min_coverage` of that outline, and of what of it is also clear of the board's own cubes
//! where the last survey placed them: the target's colour is a cube held, another colour a wrong
//! catch. A cube lying on the board behind empty jaws is further from the camera, so it looks
//! smaller and sits elsewhere in the image: it cannot fill a held cube's outline, and where it
//! overlaps it, it is kept out (the whole outline still judges when FK misplaces it). When the
//! board's cubes lie behind all of the outline in view, this view cannot tell.

use super::VisionError;
use super::jaw_view::{JawView, Outline, bounds};
use super::region_labels::{RegionLabeller, padded_rect};
use crate::config::{Config, GraspCheck};
use crate::joint::ArmJointsDeg;
use opencv::core::{Mat, Point, Rect, Scalar, Size, Vector};
use opencv::prelude::*;

/// Room around the expected outlines when the region is cut from the frame, px.
const REGION_PAD_PX: f64 = 4.0;

/// A cube on the board the check keeps out.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardCube {
    /// Centre of its top face, robot frame, mm.
    pub top_mm: [f64; 3],
    pub yaw_deg: f64,
}

/// What the check expects.
#[derive(Debug, Clone, PartialEq)]
pub struct Expected<'a> {
    /// The target's colour class.
    pub color: &'a str,
    /// The joints the arm was commanded to when the frame was taken.
    pub joints_deg: ArmJointsDeg,
    /// The board's cubes as the last survey placed them (the target among them: missed, it
    /// still lies there).
    pub board: &'a [BoardCube],
}

/// What the check measured, for the log, and its verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GraspReading {
    /// The target's colour fills the outline: the cube aimed at is held.
    pub held: bool,
    /// This view could tell (enough of the expected cube in view and clear of the board's
    /// cubes); when not, `held` is false for want of a view, not because the jaws are empty.
    pub judged: bool,
    /// The colour that fills the outline best, when one fills it at least `min_coverage`
    /// (the target's when held; another: a wrong catch).
    pub caught: Option<String>,
    /// The best-filling colour and its share of the expected outline: the lesser of its share
    /// of all the outline in view (clear of the fingers), which a cube held in front of the
    /// board fills and a cube on the board behind empty jaws, smaller and elsewhere, does not
    /// (whatever FK's error), and its share of what is also clear of the board's cubes where
    /// the last survey placed them.
    pub best_color: Option<String>,
    pub coverage: f64,
    pub whole_coverage: f64,
    pub clear_coverage: f64,
    /// Pixels of the expected outline in view and clear of the fingers, and of those also clear
    /// of the board's cubes.
    pub visible_px: f64,
    pub clear_px: f64,
    /// The held cube's offset that fits best: along the jaw faces, along the approach, mm.
    pub offset_mm: [f64; 2],
    /// Board cubes whose outlines were kept out of the count.
    pub kept_out: usize,
    /// Why it does not count as held, when it does not.
    pub reason: Option<String>,
}

/// The check with its reusable parts (colour table, CLAHE, geometry).
pub struct GraspChecker {
    view: JawView,
    labeller: RegionLabeller,
    settings: GraspCheck,
}

impl GraspChecker {
    pub fn new(config: &Config) -> Result<GraspChecker, VisionError> {
        Ok(GraspChecker {
            view: JawView::from_config(config),
            labeller: RegionLabeller::new(config)?,
            settings: config.vision.grasp.clone(),
        })
    }

    pub fn view(&self) -> &JawView {
        &self.view
    }

    /// From now on the camera is taken as turned `turn` about its own centre beyond the mount
    /// (what the visual servo's looks found from the jaw fingers).
    pub fn turn_camera(&mut self, turn: nalgebra::UnitQuaternion<f64>) {
        self.view = self.view.with_camera_turn(turn);
    }

    /// Runs the check on a BGR frame taken at `expected.joints_deg`.
    pub fn check(&mut self, bgr: &Mat, expected: &Expected) -> Result<GraspReading, VisionError> {
        let q = &expected.joints_deg;
        let outlines: Vec<((f64, f64), Outline)> = self
            .view
            .offsets_mm()
            .into_iter()
            .filter_map(|o| self.view.held_cube(q, o.0, o.1).map(|s| (o, s)))
            .collect();
        let Some(region) = region_of(&outlines, bgr.cols(), bgr.rows()) else {
            return Ok(not_judged("the jaws are out of the camera's view", 0));
        };
        let labels = self.labeller.labels(bgr, region)?;
        let origin = [f64::from(region.x), f64::from(region.y)];
        let mut fingers =
            Mat::zeros(region.height, region.width, opencv::core::CV_8UC1)?.to_mat()?;
        for finger in self.view.fingers(q) {
            fill(&mut fingers, &finger, origin)?;
        }
        let (board, kept_out) = self.board_mask(expected, region)?;
        let classes = self.labeller.colors.names.len();
        let mut best: Option<Fit> = None;
        let mut most_visible = 0.0f64;
        let mut hidden_by_board = false;
        let mut shape = Mat::zeros(region.height, region.width, opencv::core::CV_8UC1)?.to_mat()?;
        for ((along, height), outline) in &outlines {
            shape.set_to_def(&Scalar::all(0.0))?;
            fill(&mut shape, outline, origin)?;
            let t = count(
                [
                    shape.data_bytes()?,
                    fingers.data_bytes()?,
                    board.data_bytes()?,
                    labels.data_bytes()?,
                ],
                classes,
            );
            let (visible, clear) = (t.visible_px as f64, t.clear_px as f64);
            most_visible = most_visible.max(visible);
            if visible < self.settings.min_visible_px {
                continue;
            }
            // The board's cubes cover what is in view: a cube there could be theirs.
            if clear < self.settings.min_visible_px {
                hidden_by_board = true;
                continue;
            }
            for class in 0..classes {
                let share = |v: &[usize], n: f64| v.get(class).map_or(0.0, |&k| k as f64 / n);
                let (whole, apart) = (share(&t.visible, visible), share(&t.clear, clear));
                let fit = Fit {
                    class,
                    coverage: whole.min(apart),
                    whole_coverage: whole,
                    clear_coverage: apart,
                    visible_px: visible,
                    clear_px: clear,
                    offset_mm: [*along, *height],
                };
                if best.as_ref().is_none_or(|b| fit.better_than(b)) {
                    best = Some(fit);
                }
            }
        }
        let Some(fit) = best else {
            let why = if hidden_by_board {
                format!(
                    "the board's cubes lie behind all of the expected cube in view (fewer than \
                     {} px clear of them): this view cannot tell",
                    self.settings.min_visible_px
                )
            } else {
                format!(
                    "at most {most_visible:.0} px of the expected cube are in view and clear of \
                     the fingers (at least {} px needed)",
                    self.settings.min_visible_px
                )
            };
            return Ok(not_judged(&why, kept_out));
        };
        let name = self.labeller.colors.names.get(fit.class).cloned();
        let fills = fit.coverage >= self.settings.min_coverage;
        let caught = if fills { name.clone() } else { None };
        let held = caught.as_deref() == Some(expected.color);
        let reason = match &caught {
            _ if held => None,
            Some(other) => Some(format!(
                "a {other} cube is between the jaws, not the {} one aimed at",
                expected.color
            )),
            None => Some(format!(
                "no colour fills the expected cube: {} {:.0} % of it, at least {:.0} % needed",
                name.as_deref().unwrap_or("none"),
                100.0 * fit.coverage,
                100.0 * self.settings.min_coverage
            )),
        };
        Ok(GraspReading {
            held,
            judged: true,
            caught,
            best_color: name,
            coverage: fit.coverage,
            whole_coverage: fit.whole_coverage,
            clear_coverage: fit.clear_coverage,
            visible_px: fit.visible_px,
            clear_px: fit.clear_px,
            offset_mm: fit.offset_mm,
            kept_out,
            reason,
        })
    }

    /// The board's cubes, as the last survey placed them, seen from `expected.joints_deg`
    /// inside `region` and grown by `board_margin_px`; how many of them reach into it.
    fn board_mask(&self, expected: &Expected, region: Rect) -> Result<(Mat, usize), VisionError> {
        let q = &expected.joints_deg;
        let origin = [f64::from(region.x), f64::from(region.y)];
        let mut board = Mat::zeros(region.height, region.width, opencv::core::CV_8UC1)?.to_mat()?;
        let mut kept_out = 0;
        for c in expected.board {
            if let Some(o) = self.view.board_cube(q, c.top_mm, c.yaw_deg) {
                let (x0, y0, x1, y1) = bounds(&o);
                let (rx0, ry0) = (origin[0], origin[1]);
                let (rx1, ry1) = (
                    rx0 + f64::from(region.width),
                    ry0 + f64::from(region.height),
                );
                if x1 >= rx0 && x0 <= rx1 && y1 >= ry0 && y0 <= ry1 {
                    fill(&mut board, &o, origin)?;
                    kept_out += 1;
                }
            }
        }
        if kept_out > 0 && self.settings.board_margin_px >= 0.5 {
            let k = 2 * self.settings.board_margin_px.round() as i32 + 1;
            let kernel = opencv::imgproc::get_structuring_element(
                opencv::imgproc::MORPH_ELLIPSE,
                Size::new(k, k),
                Point::new(-1, -1),
            )?;
            let mut grown = Mat::default();
            opencv::imgproc::dilate_def(&board, &mut grown, &kernel)?;
            board = grown;
        }
        Ok((board, kept_out))
    }
}

/// One colour against one offset of the held cube.
struct Fit {
    class: usize,
    coverage: f64,
    whole_coverage: f64,
    clear_coverage: f64,
    visible_px: f64,
    clear_px: f64,
    offset_mm: [f64; 2],
}

impl Fit {
    fn better_than(&self, other: &Fit) -> bool {
        self.coverage > other.coverage
            || (self.coverage == other.coverage && self.visible_px > other.visible_px)
    }
}

/// What one outline holds: its pixels in view and clear of the fingers, and of those the ones
/// also clear of the board's cubes, each with the count per colour class.
struct Tally {
    visible_px: usize,
    visible: Vec<usize>,
    clear_px: usize,
    clear: Vec<usize>,
}

/// Counts the `[shape, fingers, board, labels]` masks of one region, pixel by pixel.
fn count([shape, fingers, board, labels]: [&[u8]; 4], classes: usize) -> Tally {
    let mut t = Tally {
        visible_px: 0,
        visible: vec![0; classes],
        clear_px: 0,
        clear: vec![0; classes],
    };
    let pixels = shape.iter().zip(fingers).zip(board).zip(labels);
    for (((&s, &f), &b), &l) in pixels {
        if s == 0 || f != 0 {
            continue;
        }
        let class = usize::from(l).checked_sub(1);
        t.visible_px += 1;
        if let Some(slot) = class.and_then(|c| t.visible.get_mut(c)) {
            *slot += 1;
        }
        if b == 0 {
            t.clear_px += 1;
            if let Some(slot) = class.and_then(|c| t.clear.get_mut(c)) {
                *slot += 1;
            }
        }
    }
    t
}

/// The part of a `width` x `height` frame the expected outlines cover.
fn region_of(outlines: &[((f64, f64), Outline)], width: i32, height: i32) -> Option<Rect> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (_, o) in outlines {
        let (a, b, c, d) = bounds(o);
        (x0, y0, x1, y1) = (x0.min(a), y0.min(b), x1.max(c), y1.max(d));
    }
    padded_rect((x0, y0, x1, y1), REGION_PAD_PX, width, height)
}

/// Fills a convex outline (image pixels) into `mask`, whose top-left pixel is `origin`.
fn fill(mask: &mut Mat, outline: &Outline, origin: [f64; 2]) -> Result<(), VisionError> {
    let points: Vector<Point> = outline
        .iter()
        .map(|p| {
            Point::new(
                (p[0] - origin[0]).round() as i32,
                (p[1] - origin[1]).round() as i32,
            )
        })
        .collect();
    if points.len() >= 3 {
        opencv::imgproc::fill_convex_poly_def(mask, &points, Scalar::all(255.0))?;
    }
    Ok(())
}

fn not_judged(why: &str, kept_out: usize) -> GraspReading {
    GraspReading {
        held: false,
        judged: false,
        caught: None,
        best_color: None,
        coverage: 0.0,
        whole_coverage: 0.0,
        clear_coverage: 0.0,
        visible_px: 0.0,
        clear_px: 0.0,
        offset_mm: [0.0, 0.0],
        kept_out,
        reason: Some(why.to_string()),
    }
}
