//! Colour detection inside the board's outline: one pass over the board's bounding rectangle
//! that labels the pixels (OpenCV's HSV and CLAHE redone only where a class is possible, see
//! color.rs), then per class the median, the opening and the contours only in boxes around its
//! labelled pixels. Every stage gives what it would over the whole rectangle
//! (`detect_full_region` does it that way; tests compare).

use super::super::VisionError;
use super::super::clahe::Clahe;
use super::super::color::{BgrRegion, LabelScratch};
use super::super::cubes::{
    ClassRegion, Detection, MaybeHidden, MeasureScratch, Scene, measure_class,
};
use super::super::geometry::{BoardPose, plane_above_board};
use super::super::masks::{Cells, Filters, candidate_boxes};
use super::super::parallel::run_all;
use super::VisionPipeline;
use crate::config::Vision;
use opencv::core::{Mat, Point, Rect, Scalar, Vector};
use opencv::prelude::*;

/// Samples per board outline edge when drawing the workspace mask (the lens bends them).
const OUTLINE_SAMPLES_PER_EDGE: usize = 12;

/// Extra room around a candidate box beyond the filters' reach, px.
const CANDIDATE_PAD_PX: i32 = 2;

/// The detection's buffers, kept between frames (no per-frame images).
pub(super) struct Work {
    clahe: Clahe,
    scratch: LabelScratch,
    cells: Cells,
    /// The board outline's mask over its bounding rectangle.
    mask: Mat,
    labels: Vec<u8>,
    /// One a thread.
    boxes: Vec<BoxWork>,
    /// The last frame's blobs of a cube's size with no cube's shape.
    pub(super) hidden: Vec<MaybeHidden>,
}

/// One thread's buffers for the boxes: a class's mask in a box, median-filtered, opened.
#[derive(Default)]
struct BoxWork {
    filters: Filters,
    measure: MeasureScratch,
    class: Vec<u8>,
    smooth: Vec<u8>,
    clean: Vec<u8>,
}

impl BoxWork {
    /// Class `class`'s cleaned mask in box `b` of the labels (`w` px wide) into `clean`;
    /// false when the box holds none of the class.
    fn clean_mask(&mut self, labels: &[u8], w: usize, class: usize, b: Rect, s: &Vision) -> bool {
        let (bw, bh) = (b.width as usize, b.height as usize);
        let label = (class + 1) as u8;
        self.class.clear();
        for y in b.y as usize..b.y as usize + bh {
            let row = labels.get(y * w + b.x as usize..y * w + b.x as usize + bw);
            self.class.extend(
                row.unwrap_or(&[])
                    .iter()
                    .map(|&l| if l == label { 255u8 } else { 0 }),
            );
        }
        if !self.class.contains(&255) {
            return false;
        }
        let f = &mut self.filters;
        f.median(
            &self.class,
            (bw, bh),
            s.median_px as usize,
            &mut self.smooth,
        );
        f.open(&self.smooth, (bw, bh), s.open_px as usize, &mut self.clean);
        true
    }
}

impl Work {
    pub(super) fn new(v: &Vision) -> Self {
        Work {
            clahe: Clahe::new(v.clahe_tiles as usize, v.clahe_clip_limit),
            scratch: LabelScratch::default(),
            cells: Cells::default(),
            mask: Mat::default(),
            labels: Vec::new(),
            boxes: Vec::new(),
            hidden: Vec::new(),
        }
    }
}

/// `bgr` as a continuous 8-bit BGR image, copied only when it is a view with gaps.
pub(super) fn continuous_bgr(bgr: &impl MatTraitConst) -> Result<Option<Mat>, VisionError> {
    if bgr.typ() != opencv::core::CV_8UC3 {
        return Err(VisionError::Frame(format!(
            "an 8-bit 3-channel BGR image is needed (OpenCV type {})",
            bgr.typ()
        )));
    }
    Ok(if bgr.is_continuous() {
        None
    } else {
        Some(bgr.try_clone()?)
    })
}

/// The `rect` of a continuous BGR image `bgr` as bytes.
pub(super) fn bgr_region<'a>(
    bgr: &'a impl MatTraitConst,
    rect: Rect,
) -> Result<BgrRegion<'a>, VisionError> {
    Ok(BgrRegion {
        data: bgr.data_bytes()?,
        stride: bgr.cols().max(0) as usize * 3,
        x: rect.x.max(0) as usize,
        y: rect.y.max(0) as usize,
        width: rect.width.max(0) as usize,
        height: rect.height.max(0) as usize,
    })
}

impl VisionPipeline {
    /// Colour detection: inside the board outline when `pose` is known, else everywhere. The
    /// blobs of a cube's size with no cube's shape: [`VisionPipeline::maybe_hidden`].
    pub fn detect(
        &mut self,
        bgr: &impl MatTraitConst,
        pose: Option<BoardPose>,
    ) -> Result<Vec<Detection>, VisionError> {
        self.work.hidden.clear();
        let copy = continuous_bgr(bgr)?;
        let full = Rect::new(0, 0, bgr.cols(), bgr.rows());
        let (rect, masked) = match &pose {
            Some(p) => match self.board_outline(p, full)? {
                Some((rect, outline)) => {
                    draw_mask(&mut self.work.mask, rect, &outline)?;
                    (rect, true)
                }
                None => return Ok(Vec::new()),
            },
            None => (full, false),
        };
        let w = rect.width as usize;
        let work = &mut self.work;
        let region = match &copy {
            Some(m) => bgr_region(m, rect)?,
            None => bgr_region(bgr, rect)?,
        };
        let mask = if masked {
            Some(work.mask.data_bytes()?)
        } else {
            None
        };
        self.colors.label_region(
            &region,
            mask,
            &mut work.clahe,
            &mut work.scratch,
            &mut work.labels,
            &mut work.cells,
            self.settings.detect_threads as usize,
        )?;
        let s = &self.settings;
        // How far a labelled pixel can influence the cleaned mask: the median's half
        // window, then the opening's erosion and dilation.
        let reach = (s.median_px / 2 + 2 * (s.open_px / 2)) as i32;
        let scene = Scene {
            intrinsics: &self.intrinsics,
            pose,
            board_to_robot: self.board.to_robot,
            settings: s,
            // The checkerboard's squares: the workspace whose rows equation 16 normalises by.
            workspace: self.board.outline(0.0),
        };
        // Every class's boxes, then the boxes spread over the threads, the largest first to
        // the least loaded; the detections in the order of the boxes.
        let mut jobs = Vec::new();
        for class in 0..self.colors.names.len() {
            let cells = work.cells.of(class);
            if cells.iter().any(|&c| c != 0) {
                let dims = (work.cells.cols, work.cells.rows);
                let size = (rect.width, rect.height);
                for b in candidate_boxes(cells, dims, size, reach + CANDIDATE_PAD_PX)? {
                    jobs.push((class, b));
                }
            }
        }
        let threads = (s.detect_threads as usize).clamp(1, jobs.len().max(1));
        let mut shares: Vec<(usize, Vec<usize>)> = vec![(0, Vec::new()); threads];
        let mut by_size: Vec<usize> = (0..jobs.len()).collect();
        by_size.sort_by_key(|&j| std::cmp::Reverse(jobs.get(j).map_or(0, |(_, b)| b.area())));
        for j in by_size {
            if let Some(share) = shares.iter_mut().min_by_key(|(load, _)| *load) {
                share.0 += jobs.get(j).map_or(0, |(_, b)| b.area()).max(0) as usize;
                share.1.push(j);
            }
        }
        work.boxes.resize_with(threads, BoxWork::default);
        let windows: Vec<_> = (0..self.colors.names.len())
            .map(|c| self.colors.windows_of(c))
            .collect();
        let (values, labels) = (work.scratch.values(), &work.labels);
        let (jobs, windows, scene) = (&jobs, &windows, &scene);
        let colors = &self.colors;
        let tasks = shares
            .into_iter()
            .zip(work.boxes.iter_mut())
            .map(|((_, mine), bw)| {
                type Found = (usize, Vec<Detection>, Vec<MaybeHidden>);
                move || -> Result<Vec<Found>, VisionError> {
                    let mut found = Vec::new();
                    for j in mine {
                        let Some(&(class, b)) = jobs.get(j) else {
                            continue;
                        };
                        if !bw.clean_mask(labels, w, class, b, s) {
                            continue;
                        }
                        let class_region = ClassRegion {
                            color: colors.names.get(class).map_or("", |n| n.as_str()),
                            windows: windows.get(class).map_or(&[], |w| w.as_slice()),
                            mask: &bw.clean,
                            mask_rect: b,
                            region,
                            v: values.0,
                            lo: values.1,
                            hsv: colors.hsv(),
                        };
                        let (mut dets, mut hidden) = (Vec::new(), Vec::new());
                        measure_class(
                            scene,
                            &class_region,
                            &mut bw.measure,
                            &mut dets,
                            &mut hidden,
                        )?;
                        found.push((j, dets, hidden));
                    }
                    Ok(found)
                }
            })
            .collect();
        let mut found = Vec::new();
        for share in run_all(tasks)? {
            found.extend(share?);
        }
        found.sort_by_key(|(j, _, _)| *j);
        let mut out = Vec::new();
        for (_, dets, hidden) in found {
            out.extend(dets);
            work.hidden.extend(hidden);
        }
        Ok(out)
    }

    /// The blobs of the last `detect` that are of a cube's colour and size but not of its
    /// shape: a cube may be hidden there (under the jaws' fingers, say).
    pub fn maybe_hidden(&self) -> &[MaybeHidden] {
        &self.work.hidden
    }

    /// The workspace mask (board outline, lifted to the cube tops) as a full-frame image.
    pub fn workspace_mask(
        &self,
        pose: &BoardPose,
        width: i32,
        height: i32,
    ) -> Result<Mat, VisionError> {
        let mut full = Mat::zeros(height, width, opencv::core::CV_8UC1)?.to_mat()?;
        if let Some((rect, outline)) = self.board_outline(pose, Rect::new(0, 0, width, height))? {
            let mut mask = Mat::default();
            draw_mask(&mut mask, rect, &outline)?;
            let mut dst = Mat::roi_mut(&mut full, rect)?;
            mask.copy_to(&mut dst)?;
        }
        Ok(full)
    }

    /// The board outline's bounding box in the image and the outline in the box's pixels.
    pub(super) fn board_outline(
        &self,
        pose: &BoardPose,
        full: Rect,
    ) -> Result<Option<(Rect, Vector<Point>)>, VisionError> {
        // The outline on the board and lifted to the cube tops: seen obliquely, a top near
        // the far edge lies beyond the board's own outline in the image.
        let corners = self.board.outline(self.settings.board_margin_mm);
        let lift = nalgebra::Vector3::new(
            0.0,
            0.0,
            plane_above_board(pose, self.settings.cube_size_mm),
        );
        let mut cloud = Vector::<opencv::core::Point2f>::new();
        for z in [nalgebra::Vector3::zeros(), lift] {
            for (&a, &b) in corners.iter().zip(corners.iter().cycle().skip(1)) {
                let (a, b) = (a + z, b + z);
                for n in 0..OUTLINE_SAMPLES_PER_EDGE {
                    let t = n as f64 / OUTLINE_SAMPLES_PER_EDGE as f64;
                    if let Some(px) = self.intrinsics.project(&(pose * (a + (b - a) * t))) {
                        cloud.push(opencv::core::Point2f::new(px[0] as f32, px[1] as f32));
                    }
                }
            }
        }
        let mut hull = Vector::<opencv::core::Point2f>::new();
        if cloud.len() >= 3 {
            opencv::imgproc::convex_hull(&cloud, &mut hull, false, true)?;
        }
        if hull.len() < 3 {
            return Ok(None);
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in hull.iter() {
            let (x, y) = (f64::from(p.x), f64::from(p.y));
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
        let clamp = |v: f64, hi: i32| (v.floor().max(0.0) as i32).min(hi);
        let (rx0, ry0) = (clamp(x0, full.width), clamp(y0, full.height));
        let (rx1, ry1) = (clamp(x1 + 1.0, full.width), clamp(y1 + 1.0, full.height));
        if rx1 - rx0 < 2 || ry1 - ry0 < 2 {
            return Ok(None);
        }
        let rect = Rect::new(rx0, ry0, rx1 - rx0, ry1 - ry0);
        let outline = hull
            .iter()
            .map(|p| {
                Point::new(
                    f64::from(p.x).round() as i32 - rect.x,
                    f64::from(p.y).round() as i32 - rect.y,
                )
            })
            .collect();
        Ok(Some((rect, outline)))
    }
}

/// `outline` filled (255) in `mask`, made the size of `rect` and cleared first.
pub(super) fn draw_mask(mask: &mut Mat, rect: Rect, outline: &Vector<Point>) -> opencv::Result<()> {
    if mask.rows() != rect.height
        || mask.cols() != rect.width
        || mask.typ() != opencv::core::CV_8UC1
    {
        *mask = Mat::zeros(rect.height, rect.width, opencv::core::CV_8UC1)?.to_mat()?;
    } else {
        mask.set_to_def(&Scalar::all(0.0))?;
    }
    let mut polys = Vector::<Vector<Point>>::new();
    polys.push(outline.clone());
    opencv::imgproc::fill_poly_def(mask, &polys, Scalar::all(255.0))
}
