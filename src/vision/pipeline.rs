//! The per-frame pipeline: register the board (tracked from the last good pose or FK; the
//! whole-grid finder as a second try; the last good pose as a declared fallback), then one HSV
//! conversion of the board region, CLAHE on V, one label per pixel, and per class a median,
//! an opening, external contours and the cube measurements.

use super::VisionError;
use super::board::BoardModel;
use super::color::ColorTable;
use super::cubes::{ClassRegion, Detection, Scene, measure_class};
use super::geometry::{
    BoardPose, Intrinsics, board_to_robot, camera_to_robot_fk, plane_above_board,
};
use super::markers::MarkerLayout;
use super::register::{BoardFix, PoseCheck, PoseSource, Registrar, RegistrationMiss};
use crate::camera::Frame;
use crate::config::{Config, RegistrationMethod, Vision};
use crate::joint::ArmJointsDeg;
use crate::kinematics::Arm;
use nalgebra::Isometry3;
use opencv::core::{Mat, Point, Ptr, Rect, Scalar, Size, Vector};
use opencv::imgproc::CLAHE;
use opencv::prelude::*;

/// Samples per board outline edge when drawing the workspace mask (the lens bends them).
const OUTLINE_SAMPLES_PER_EDGE: usize = 12;

/// What one frame gave: how the board was registered and the cubes found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrameReport {
    pub workspace_found: bool,
    pub corners_used: usize,
    pub reprojection_rms_px: Option<f64>,
    /// "tracked", "chessboard", "aruco", "fallback" (last good pose reused) or "none".
    pub pose_source: String,
    /// Why the frame's own registration failed, when it did.
    pub registration_note: Option<String>,
    /// How the pose was chosen: the hypotheses the whole board was judged against, the
    /// chosen one's score and the runner-up's (checkerboard methods).
    pub pose_check: Option<PoseCheck>,
    pub detections: Vec<Detection>,
}

/// A board pose for this frame, and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Registered {
    pub pose: Option<BoardPose>,
    pub fix: Option<BoardFix>,
    /// How the whole board judged the pose (a fresh one's, or a fallback's re-check).
    pub check: Option<PoseCheck>,
    pub source: &'static str,
    pub note: Option<String>,
}

pub struct VisionPipeline {
    pub intrinsics: Intrinsics,
    pub board: BoardModel,
    pub settings: Vision,
    registration: crate::config::Registration,
    /// `[workspace] method`.
    pub method: RegistrationMethod,
    markers: Option<MarkerLayout>,
    min_markers: usize,
    colors: ColorTable,
    clahe: Ptr<CLAHE>,
    open_kernel: Mat,
    board_to_robot: Isometry3<f64>,
    config: Config,
    arm: Arm,
    last_good: Option<BoardPose>,
    /// Images reused from frame to frame (no per-frame or per-class allocations).
    work: Work,
}

/// The detection's intermediate images, kept between frames.
#[derive(Default)]
struct Work {
    hsv: Mat,
    v_raw: Mat,
    v_eq: Mat,
    labels: Mat,
    class_mask: Mat,
    smooth: Mat,
    clean: Mat,
}

/// A blob's measurement pads its box by this share of its size (cubes.rs, glare): the
/// candidate boxes leave that much room, and a little more.
const CANDIDATE_PAD_SHARE: f64 = 0.2;
/// Extra room around a candidate box beyond the filters' reach, px.
const CANDIDATE_PAD_PX: i32 = 2;

/// Side of the coarse cells the candidate boxes are found on, px.
const CELL_PX: usize = 4;

/// Per class, the coarse cells (`CELL_PX` square) holding at least one of its labels: one
/// `cols` x `rows` byte image per class, 255 where occupied.
fn occupied_cells(labels: &[u8], width: usize, classes: usize) -> (Vec<Vec<u8>>, usize, usize) {
    let width = width.max(1);
    let height = labels.len() / width;
    let (cols, rows) = (width.div_ceil(CELL_PX), height.div_ceil(CELL_PX));
    let mut cells = vec![vec![0u8; cols * rows]; classes];
    for (y, row) in labels.chunks_exact(width).enumerate() {
        let base = (y / CELL_PX) * cols;
        for (x, &l) in row.iter().enumerate() {
            if l != 0
                && let Some(slot) = cells
                    .get_mut(usize::from(l) - 1)
                    .and_then(|c| c.get_mut(base + x / CELL_PX))
            {
                *slot = 255;
            }
        }
    }
    (cells, cols, rows)
}

/// Boxes (in the labels' coordinates, `width` x `height` px) around the connected groups of
/// one class's occupied cells, each grown by the filters' reach (`filter_reach`, px), the blob
/// measurement's glare pad and a margin, overlapping boxes merged: every pixel of the class
/// lies in one box, with a ring free of it inside and outside the box's edge wider than the
/// filters reach, so filtering a box gives what filtering the whole image would there.
fn candidate_boxes(
    cells: &[u8],
    (cols, rows): (usize, usize),
    (width, height): (i32, i32),
    filter_reach: i32,
) -> Result<Vec<Rect>, VisionError> {
    let grid = Mat::new_rows_cols_with_data(rows as i32, cols as i32, cells)?;
    let mut contours = Vector::<Vector<Point>>::new();
    opencv::imgproc::find_contours(
        &grid,
        &mut contours,
        opencv::imgproc::RETR_EXTERNAL,
        opencv::imgproc::CHAIN_APPROX_SIMPLE,
        Point::new(0, 0),
    )?;
    let cell = CELL_PX as i32;
    let mut boxes: Vec<Rect> = Vec::new();
    for c in contours.iter() {
        let r = opencv::imgproc::bounding_rect(&c)?;
        let r = Rect::new(r.x * cell, r.y * cell, r.width * cell, r.height * cell);
        let glare = (f64::from(r.width.max(r.height)) * CANDIDATE_PAD_SHARE).ceil() as i32;
        let pad = filter_reach + glare + CANDIDATE_PAD_PX;
        boxes.push(grow_within(r, pad, width, height));
    }
    // Merge until no two boxes overlap (a handful of boxes: quadratic is fine).
    let mut merged = true;
    while merged {
        merged = false;
        'outer: for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                if let (Some(&a), Some(&b)) = (boxes.get(i), boxes.get(j))
                    && overlaps(a, b)
                {
                    let x0 = a.x.min(b.x);
                    let y0 = a.y.min(b.y);
                    let x1 = (a.x + a.width).max(b.x + b.width);
                    let y1 = (a.y + a.height).max(b.y + b.height);
                    if let Some(slot) = boxes.get_mut(i) {
                        *slot = Rect::new(x0, y0, x1 - x0, y1 - y0);
                    }
                    boxes.swap_remove(j);
                    merged = true;
                    break 'outer;
                }
            }
        }
    }
    boxes.sort_by_key(|r| (r.y, r.x));
    Ok(boxes)
}

fn grow_within(r: Rect, pad: i32, w: i32, h: i32) -> Rect {
    let (x0, y0) = ((r.x - pad).max(0), (r.y - pad).max(0));
    let (x1, y1) = ((r.x + r.width + pad).min(w), (r.y + r.height + pad).min(h));
    Rect::new(x0, y0, (x1 - x0).max(0), (y1 - y0).max(0))
}

fn overlaps(a: Rect, b: Rect) -> bool {
    a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height
}

impl VisionPipeline {
    pub fn new(config: &Config) -> Result<Self, VisionError> {
        let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
        let v = &config.vision;
        let tiles = v.clahe_tiles as i32;
        let clahe = opencv::imgproc::create_clahe(v.clahe_clip_limit, Size::new(tiles, tiles))?;
        let k = v.open_px as i32;
        let open_kernel = opencv::imgproc::get_structuring_element(
            opencv::imgproc::MORPH_RECT,
            Size::new(k, k),
            Point::new(-1, -1),
        )?;
        Ok(VisionPipeline {
            intrinsics: Intrinsics::from_config(&config.camera)?,
            board: BoardModel::from_config(&config.board),
            settings: v.clone(),
            registration: v.registration.clone(),
            method: config.workspace.method,
            markers: match config.workspace.method {
                RegistrationMethod::Aruco => Some(MarkerLayout::new(&config.workspace.aruco)?),
                RegistrationMethod::Checkerboard => None,
            },
            min_markers: config.workspace.aruco.min_markers as usize,
            colors: ColorTable::new(&config.colors),
            clahe,
            open_kernel,
            board_to_robot: board_to_robot(config),
            config: config.clone(),
            arm: Arm::from_config(config),
            last_good: None,
            work: Work::default(),
        })
    }

    /// The board pose the model expects with the arm at `q` (FK and the camera mount).
    pub fn fk_pose(&self, q: &ArmJointsDeg) -> BoardPose {
        let cam = camera_to_robot_fk(&self.config, &self.arm.chain, q);
        cam.inverse() * self.board_to_robot
    }

    /// Seeds the tracking with a pose (e.g. from an empty-board registration).
    pub fn set_last_good(&mut self, pose: Option<BoardPose>) {
        self.last_good = pose;
    }

    pub fn last_good(&self) -> Option<BoardPose> {
        self.last_good
    }

    pub fn registrar(&self) -> Registrar<'_> {
        Registrar {
            intrinsics: &self.intrinsics,
            board: &self.board,
            settings: &self.registration,
            markers: self.markers.as_ref(),
            min_markers: self.min_markers,
        }
    }

    /// Registers the board in `gray` with the arm commanded to `q`.
    pub fn register(&mut self, gray: &Mat, q: &ArmJointsDeg) -> Result<Registered, VisionError> {
        let fk = self.fk_pose(q);
        let r = self.registrar();
        let mut note = None;
        if self.method == RegistrationMethod::Aruco {
            match r.find_markers(gray, &self.last_good.unwrap_or(fk))? {
                Ok(fix) => return Ok(self.accept(fix)),
                Err(miss) => return self.fall_back(gray, miss.reason),
            }
        }
        // From the last good pose first (cheap: no search), then from FK with the search.
        if let Some(last) = self.last_good {
            match r.track(gray, &last, false)? {
                Ok(fix) => return Ok(self.accept(fix)),
                Err(miss) => note = Some(miss.reason),
            }
        }
        match r.track(gray, &fk, true)? {
            Ok(fix) => return Ok(self.accept(fix)),
            Err(miss) => {
                note = Some(note.map_or(miss.reason.clone(), |n| {
                    format!("{n}; from FK: {}", miss.reason)
                }))
            }
        }
        if self.last_good.is_none() {
            for delta in base_sweep(&self.registration) {
                let mut turned = *q;
                turned[0] += delta;
                if let Ok(fix) = r.track(gray, &self.fk_pose(&turned), true)? {
                    return Ok(self.accept(fix));
                }
            }
        }
        if let Ok(fix) = r.find_chessboard(gray, &self.last_good.unwrap_or(fk), true)? {
            return Ok(self.accept(fix));
        }
        self.fall_back(gray, note.unwrap_or_default())
    }

    /// No pose from this frame: the last good one if the whole board model still fits it
    /// (declared as a fallback), or none.
    fn fall_back(&self, gray: &Mat, note: String) -> Result<Registered, VisionError> {
        let none = |why: String| Registered {
            pose: None,
            fix: None,
            check: None,
            source: "none",
            note: Some(why),
        };
        let Some(pose) = self.last_good else {
            return Ok(none(format!(
                "{note}; no earlier board pose to fall back on"
            )));
        };
        Ok(match self.registrar().verify(gray, &pose)? {
            Ok(check) => Registered {
                pose: Some(pose),
                fix: None,
                check: Some(check),
                source: "fallback",
                note: Some(format!(
                    "{note}; using the last good board pose (the board model still fits it)"
                )),
            },
            Err(why) => none(format!(
                "{note}; the last good board pose no longer fits this frame ({why})"
            )),
        })
    }

    /// Empty-board registration (seeds the tracking): the whole-grid finder, or the markers
    /// with `method = "aruco"`. Why it failed when it did.
    pub fn register_empty(
        &mut self,
        gray: &Mat,
        q: &ArmJointsDeg,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let prior = self.last_good.unwrap_or_else(|| self.fk_pose(q));
        let r = self.registrar();
        let fix = match self.method {
            RegistrationMethod::Aruco => r.find_markers(gray, &prior)?,
            RegistrationMethod::Checkerboard => r.find_chessboard(gray, &prior, false)?,
        };
        if let Ok(f) = &fix {
            self.last_good = Some(f.pose);
        }
        Ok(fix)
    }

    fn accept(&mut self, fix: BoardFix) -> Registered {
        self.last_good = Some(fix.pose);
        Registered {
            pose: Some(fix.pose),
            source: match fix.source {
                PoseSource::Chessboard => "chessboard",
                PoseSource::Tracked => "tracked",
                PoseSource::Aruco => "aruco",
            },
            check: fix.check.clone(),
            fix: Some(fix),
            note: None,
        }
    }

    /// The whole pipeline on a survey frame taken with the arm commanded to `q`.
    pub fn process(&mut self, frame: &Frame, q: &ArmJointsDeg) -> Result<FrameReport, VisionError> {
        let bgr = frame_mat(frame)?;
        let mut gray = Mat::default();
        opencv::imgproc::cvt_color_def(&bgr, &mut gray, opencv::imgproc::COLOR_BGR2GRAY)?;
        let reg = self.register(&gray, q)?;
        let detections = self.detect(&bgr, reg.pose)?;
        Ok(FrameReport {
            workspace_found: reg.pose.is_some(),
            corners_used: reg.fix.as_ref().map_or(0, |f| f.corners_used),
            reprojection_rms_px: reg.fix.as_ref().map(|f| f.rms_px),
            pose_source: reg.source.to_string(),
            registration_note: reg.note,
            pose_check: reg.check,
            detections,
        })
    }

    /// Pixel-only detections on the whole image (no board, area limits from the config).
    pub fn process_whole_image(&mut self, frame: &Frame) -> Result<FrameReport, VisionError> {
        let bgr = frame_mat(frame)?;
        Ok(FrameReport {
            workspace_found: false,
            corners_used: 0,
            reprojection_rms_px: None,
            pose_source: "none".into(),
            registration_note: None,
            pose_check: None,
            detections: self.detect(&bgr, None)?,
        })
    }

    /// Colour detection: inside the board outline when `pose` is known, else everywhere.
    ///
    /// One HSV conversion and one CLAHE of the board's bounding rectangle, one label per
    /// pixel; then the median, the opening and the contours of each class only inside the
    /// boxes around the labelled pixels (padded so that the filters see exactly what they
    /// would over the whole rectangle), never over the whole rectangle per class.
    pub fn detect(
        &mut self,
        bgr: &Mat,
        pose: Option<BoardPose>,
    ) -> Result<Vec<Detection>, VisionError> {
        let full = Rect::new(0, 0, bgr.cols(), bgr.rows());
        let (rect, mask) = match &pose {
            Some(p) => match self.board_region(p, full)? {
                Some(r) => r,
                None => return Ok(Vec::new()),
            },
            None => (full, None),
        };
        let w = &mut self.work;
        let region = Mat::roi(bgr, rect)?;
        opencv::imgproc::cvt_color_def(&region, &mut w.hsv, opencv::imgproc::COLOR_BGR2HSV)?;
        opencv::core::extract_channel(&w.hsv, &mut w.v_raw, 2)?;
        self.clahe.apply(&w.v_raw, &mut w.v_eq)?;
        if w.labels.rows() != rect.height || w.labels.cols() != rect.width {
            w.labels = Mat::zeros(rect.height, rect.width, opencv::core::CV_8UC1)?.to_mat()?;
        }
        {
            let mask_bytes = match &mask {
                Some(m) => Some(m.data_bytes()?),
                None => None,
            };
            self.colors.label_image(
                w.hsv.data_bytes()?,
                w.v_eq.data_bytes()?,
                mask_bytes,
                w.labels.data_bytes_mut()?,
            );
        }
        // How far a labelled pixel can influence the cleaned mask: the median's half
        // window, then the opening's erosion and dilation.
        let filter_reach = (self.settings.median_px / 2 + 2 * (self.settings.open_px / 2)) as i32;
        let (cells, cols, rows) = occupied_cells(
            w.labels.data_bytes()?,
            rect.width as usize,
            self.colors.names.len(),
        );
        let scene = Scene {
            intrinsics: &self.intrinsics,
            pose,
            board_to_robot: self.board_to_robot,
            settings: &self.settings,
            // The checkerboard's squares: the workspace whose rows equation 16 normalises by.
            workspace: self.board.outline(0.0),
        };
        let mut out = Vec::new();
        for ((i, name), cells) in self.colors.names.iter().enumerate().zip(&cells) {
            if !cells.iter().any(|&c| c != 0) {
                continue;
            }
            let boxes =
                candidate_boxes(cells, (cols, rows), (rect.width, rect.height), filter_reach)?;
            let windows = self.colors.windows_of(i);
            for b in &boxes {
                let labels = Mat::roi(&w.labels, *b)?;
                opencv::core::compare(
                    &labels,
                    &Scalar::all((i + 1) as f64),
                    &mut w.class_mask,
                    opencv::core::CMP_EQ,
                )?;
                if opencv::core::count_non_zero(&w.class_mask)? == 0 {
                    continue;
                }
                opencv::imgproc::median_blur(
                    &w.class_mask,
                    &mut w.smooth,
                    self.settings.median_px as i32,
                )?;
                opencv::imgproc::morphology_ex(
                    &w.smooth,
                    &mut w.clean,
                    opencv::imgproc::MORPH_OPEN,
                    &self.open_kernel,
                    Point::new(-1, -1),
                    1,
                    opencv::core::BORDER_CONSTANT,
                    opencv::imgproc::morphology_default_border_value()?,
                )?;
                let hsv = Mat::roi(&w.hsv, *b)?.try_clone()?;
                let class = ClassRegion {
                    color: name,
                    windows: &windows,
                    mask: &w.clean,
                    hsv: &hsv,
                    offset: Point::new(rect.x + b.x, rect.y + b.y),
                };
                measure_class(&scene, &class, &mut out)?;
            }
        }
        Ok(out)
    }

    /// The workspace mask (board outline, lifted to the cube tops) as a full-frame image.
    pub fn workspace_mask(
        &self,
        pose: &BoardPose,
        width: i32,
        height: i32,
    ) -> Result<Mat, VisionError> {
        let mut full = Mat::zeros(height, width, opencv::core::CV_8UC1)?.to_mat()?;
        if let Some((rect, Some(mask))) = self.board_region(pose, Rect::new(0, 0, width, height))? {
            let mut dst = Mat::roi_mut(&mut full, rect)?;
            mask.copy_to(&mut dst)?;
        }
        Ok(full)
    }

    /// The board outline's bounding box in the image and the outline's mask inside it.
    fn board_region(
        &self,
        pose: &BoardPose,
        full: Rect,
    ) -> Result<Option<(Rect, Option<Mat>)>, VisionError> {
        // The outline on the board and lifted to the cube tops: seen obliquely, a top near
        // the far edge lies beyond the board's own outline in the image.
        let corners = self.board.outline(self.settings.board_margin_mm);
        let lift = nalgebra::Vector3::new(
            0.0,
            0.0,
            plane_above_board(pose, self.settings.cube_size_mm),
        );
        let mut points: Vec<[f64; 2]> = Vec::new();
        for z in [nalgebra::Vector3::zeros(), lift] {
            for (&a, &b) in corners.iter().zip(corners.iter().cycle().skip(1)) {
                let (a, b) = (a + z, b + z);
                for n in 0..OUTLINE_SAMPLES_PER_EDGE {
                    let t = n as f64 / OUTLINE_SAMPLES_PER_EDGE as f64;
                    if let Some(px) = self.intrinsics.project(&(pose * (a + (b - a) * t))) {
                        points.push(px);
                    }
                }
            }
        }
        let cloud: Vector<opencv::core::Point2f> = points
            .iter()
            .map(|p| opencv::core::Point2f::new(p[0] as f32, p[1] as f32))
            .collect();
        let mut hull = Vector::<opencv::core::Point2f>::new();
        if cloud.len() >= 3 {
            opencv::imgproc::convex_hull(&cloud, &mut hull, false, true)?;
        }
        let poly: Vec<[f64; 2]> = hull
            .iter()
            .map(|p| [f64::from(p.x), f64::from(p.y)])
            .collect();
        if poly.len() < 3 {
            return Ok(None);
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in &poly {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        let clamp = |v: f64, hi: i32| (v.floor().max(0.0) as i32).min(hi);
        let (rx0, ry0) = (clamp(x0, full.width), clamp(y0, full.height));
        let (rx1, ry1) = (clamp(x1 + 1.0, full.width), clamp(y1 + 1.0, full.height));
        if rx1 - rx0 < 2 || ry1 - ry0 < 2 {
            return Ok(None);
        }
        let rect = Rect::new(rx0, ry0, rx1 - rx0, ry1 - ry0);
        let mut mask = Mat::zeros(rect.height, rect.width, opencv::core::CV_8UC1)?.to_mat()?;
        let pts: Vector<Point> = poly
            .iter()
            .map(|p| Point::new(p[0].round() as i32 - rect.x, p[1].round() as i32 - rect.y))
            .collect();
        let mut polys = Vector::<Vector<Point>>::new();
        polys.push(pts);
        opencv::imgproc::fill_poly_def(&mut mask, &polys, Scalar::all(255.0))?;
        Ok(Some((rect, Some(mask))))
    }
}

/// A frame as a BGR matrix, checked for size.
pub fn frame_mat(frame: &Frame) -> Result<Mat, VisionError> {
    let expected = frame.width_px as usize * frame.height_px as usize * 3;
    if frame.bgr.len() != expected || frame.width_px == 0 || frame.height_px == 0 {
        return Err(VisionError::Frame(format!(
            "{} bytes for a {}x{} BGR frame (expected {expected})",
            frame.bgr.len(),
            frame.width_px,
            frame.height_px
        )));
    }
    Ok(frame.to_mat()?)
}

/// The cold start's base offsets to try, nearest first: +s, -s, +2s, -2s, .. up to the sweep.
fn base_sweep(r: &crate::config::Registration) -> Vec<f64> {
    let steps = (r.cold_base_sweep_deg / r.cold_base_step_deg).floor() as usize;
    (1..=steps)
        .flat_map(|k| {
            let d = k as f64 * r.cold_base_step_deg;
            [d, -d]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_boxes_cover_every_pixel_of_a_class_with_a_free_ring_and_never_overlap() {
        let (w, h) = (200usize, 120usize);
        let mut labels = vec![0u8; w * h];
        // Class 1: two blobs close enough to merge and one far off; class 2: one blob.
        for (x0, y0, l) in [(20, 20, 1u8), (52, 24, 1), (150, 80, 1), (100, 30, 2)] {
            for y in y0..y0 + 12 {
                for x in x0..x0 + 12 {
                    labels[y * w + x] = l;
                }
            }
        }
        let (cells, cols, rows) = occupied_cells(&labels, w, 2);
        let reach = 6;
        let boxes = candidate_boxes(&cells[0], (cols, rows), (w as i32, h as i32), reach).unwrap();
        assert_eq!(boxes.len(), 2, "{boxes:?}");
        for (i, a) in boxes.iter().enumerate() {
            for b in boxes.iter().skip(i + 1) {
                assert!(!overlaps(*a, *b), "{a:?} {b:?}");
            }
        }
        for y in 0..h as i32 {
            for x in 0..w as i32 {
                if labels[y as usize * w + x as usize] != 1 {
                    continue;
                }
                // Inside a box, and at least `reach` from its edge unless the image ends there.
                assert!(boxes.iter().any(|b| {
                    x - b.x >= reach
                        && y - b.y >= reach
                        && b.x + b.width - 1 - x >= reach
                        && b.y + b.height - 1 - y >= reach
                }));
            }
        }
        // Class 2's blob is in none of class 1's boxes' business: its own box only.
        let other = candidate_boxes(&cells[1], (cols, rows), (w as i32, h as i32), reach).unwrap();
        assert_eq!(other.len(), 1);
    }
}
