//! The grasp check at the lift pose: does the jaws' grip hold the cube aimed at?
//!
//! It knows what to expect ([`JawView`]): where a held cube of `vision.cube_size_mm` appears
//! between the jaws for the commanded joints (the wrist roll turns it), within the offsets the
//! jaws allow, and what of it the fingers hide. The board's own cubes, where the last survey
//! placed them, are kept out. Inside what is left of the outline one colour class must fill at
//! least `min_coverage`: the target's colour is a cube held, another colour a wrong catch. A
//! cube lying on the board behind empty jaws is further from the camera, so it looks smaller and
//! sits elsewhere in the image: it cannot fill a held cube's outline.

use super::VisionError;
use super::color::ColorTable;
use super::jaw_view::{JawView, Outline, bounds};
use crate::config::{Config, GraspCheck};
use crate::joint::ArmJointsDeg;
use opencv::core::{Mat, Point, Ptr, Rect, Scalar, Size, Vector};
use opencv::imgproc::CLAHE;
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
    /// The colour that fills the outline best, when one fills it at least `min_coverage`
    /// (the target's when held; another: a wrong catch).
    pub caught: Option<String>,
    /// The best-filling colour and its share of the visible outline.
    pub best_color: Option<String>,
    pub coverage: f64,
    /// Pixels of the expected outline in view, clear of the fingers and the board's cubes.
    pub visible_px: f64,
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
    colors: ColorTable,
    clahe: Ptr<CLAHE>,
    settings: GraspCheck,
}

impl GraspChecker {
    pub fn new(config: &Config) -> Result<GraspChecker, VisionError> {
        let tiles = config.vision.clahe_tiles as i32;
        Ok(GraspChecker {
            view: JawView::from_config(config),
            colors: ColorTable::new(&config.colors),
            clahe: opencv::imgproc::create_clahe(
                config.vision.clahe_clip_limit,
                Size::new(tiles, tiles),
            )?,
            settings: config.vision.grasp.clone(),
        })
    }

    pub fn view(&self) -> &JawView {
        &self.view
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
        let labels = self.labels(bgr, region)?;
        let origin = [f64::from(region.x), f64::from(region.y)];
        let mut keep_out =
            Mat::zeros(region.height, region.width, opencv::core::CV_8UC1)?.to_mat()?;
        for finger in self.view.fingers(q) {
            fill(&mut keep_out, &finger, origin)?;
        }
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
        let mut both = Mat::default();
        opencv::core::bitwise_or_def(&keep_out, &board, &mut both)?;
        let keep_out = both;
        let classes = self.colors.names.len();
        let mut best: Option<Fit> = None;
        let mut most_visible = 0.0f64;
        let mut shape = Mat::zeros(region.height, region.width, opencv::core::CV_8UC1)?.to_mat()?;
        for ((along, height), outline) in &outlines {
            shape.set_to_def(&Scalar::all(0.0))?;
            fill(&mut shape, outline, origin)?;
            let (visible, counts) = count(
                shape.data_bytes()?,
                keep_out.data_bytes()?,
                labels.data_bytes()?,
                classes,
            );
            most_visible = most_visible.max(visible as f64);
            if (visible as f64) < self.settings.min_visible_px {
                continue;
            }
            for (class, &k) in counts.iter().enumerate() {
                let fit = Fit {
                    class,
                    coverage: k as f64 / visible as f64,
                    visible_px: visible as f64,
                    offset_mm: [*along, *height],
                };
                if best.as_ref().is_none_or(|b| fit.better_than(b)) {
                    best = Some(fit);
                }
            }
        }
        let Some(fit) = best else {
            return Ok(not_judged(
                &format!(
                    "at most {most_visible:.0} px of the expected cube are in view and clear of \
                     the fingers and the board's cubes (at least {} px needed)",
                    self.settings.min_visible_px
                ),
                kept_out,
            ));
        };
        let name = self.colors.names.get(fit.class).cloned();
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
            caught,
            best_color: name,
            coverage: fit.coverage,
            visible_px: fit.visible_px,
            offset_mm: fit.offset_mm,
            kept_out,
            reason,
        })
    }

    /// One colour label per pixel of `region` (V equalised as the survey's detection does).
    fn labels(&mut self, bgr: &Mat, region: Rect) -> Result<Mat, VisionError> {
        let part = Mat::roi(bgr, region)?.try_clone()?;
        let mut hsv = Mat::default();
        opencv::imgproc::cvt_color_def(&part, &mut hsv, opencv::imgproc::COLOR_BGR2HSV)?;
        let mut v = Mat::default();
        opencv::core::extract_channel(&hsv, &mut v, 2)?;
        let mut v_eq = Mat::default();
        self.clahe.apply(&v, &mut v_eq)?;
        let mut labels =
            Mat::zeros(region.height, region.width, opencv::core::CV_8UC1)?.to_mat()?;
        self.colors.label_image(
            hsv.data_bytes()?,
            v_eq.data_bytes()?,
            None,
            labels.data_bytes_mut()?,
        );
        Ok(labels)
    }
}

/// One colour against one offset of the held cube.
struct Fit {
    class: usize,
    coverage: f64,
    visible_px: f64,
    offset_mm: [f64; 2],
}

impl Fit {
    fn better_than(&self, other: &Fit) -> bool {
        self.coverage > other.coverage
            || (self.coverage == other.coverage && self.visible_px > other.visible_px)
    }
}

/// Pixels inside `shape` and outside `keep_out`, and how many of them each class labels.
fn count(shape: &[u8], keep_out: &[u8], labels: &[u8], classes: usize) -> (usize, Vec<usize>) {
    let mut visible = 0;
    let mut counts = vec![0usize; classes];
    for ((&s, &k), &l) in shape.iter().zip(keep_out).zip(labels) {
        if s != 0 && k == 0 {
            visible += 1;
            if let Some(slot) = usize::from(l)
                .checked_sub(1)
                .and_then(|c| counts.get_mut(c))
            {
                *slot += 1;
            }
        }
    }
    (visible, counts)
}

/// The part of a `width` x `height` frame the expected outlines cover.
fn region_of(outlines: &[((f64, f64), Outline)], width: i32, height: i32) -> Option<Rect> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (_, o) in outlines {
        let (a, b, c, d) = bounds(o);
        (x0, y0, x1, y1) = (x0.min(a), y0.min(b), x1.max(c), y1.max(d));
    }
    let clamp = |v: f64, hi: i32| (v.max(0.0) as i32).min(hi);
    let (rx0, ry0) = (
        clamp((x0 - REGION_PAD_PX).floor(), width),
        clamp((y0 - REGION_PAD_PX).floor(), height),
    );
    let (rx1, ry1) = (
        clamp((x1 + REGION_PAD_PX).ceil(), width),
        clamp((y1 + REGION_PAD_PX).ceil(), height),
    );
    (rx1 - rx0 >= 2 && ry1 - ry0 >= 2).then(|| Rect::new(rx0, ry0, rx1 - rx0, ry1 - ry0))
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
        caught: None,
        best_color: None,
        coverage: 0.0,
        visible_px: 0.0,
        offset_mm: [0.0, 0.0],
        kept_out,
        reason: Some(why.to_string()),
    }
}
