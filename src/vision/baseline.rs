//! The original host program's detection, as a benchmark baseline only: for every colour it
//! undistorts the whole frame, converts to HSV, equalises V with CLAHE, zeroes everything
//! outside the board outline, thresholds, median-filters, opens, finds external contours,
//! filters them by a fixed pixel-area window and takes their centroids.

use super::VisionError;
use crate::config::{Config, HsvRange};
use opencv::core::{Mat, Point, Ptr, Scalar, Size, Vector};
use opencv::imgproc::CLAHE;
use opencv::prelude::*;

pub struct OriginalPipeline {
    k: Mat,
    d: Mat,
    classes: Vec<(String, Vec<HsvRange>)>,
    clahe: Ptr<CLAHE>,
    kernel: Mat,
    median_px: i32,
    area_px: [f64; 2],
    /// The board outline, full-frame mask (the original computed it once at start-up).
    board_mask: Mat,
}

impl OriginalPipeline {
    pub fn new(config: &Config, board_mask: Mat) -> Result<Self, VisionError> {
        let c = &config.camera;
        let v = &config.vision;
        let k = Mat::from_slice_2d(&[
            [c.fx_px, 0.0, c.cx_px],
            [0.0, c.fy_px, c.cy_px],
            [0.0, 0.0, 1.0],
        ])?;
        let d = Mat::from_slice(&c.distortion)?.try_clone()?;
        let tiles = v.clahe_tiles as i32;
        let n = v.open_px as i32;
        Ok(OriginalPipeline {
            k,
            d,
            classes: config
                .colors
                .iter()
                .map(|(n, c)| (n.clone(), c.hsv.clone()))
                .collect(),
            clahe: opencv::imgproc::create_clahe(v.clahe_clip_limit, Size::new(tiles, tiles))?,
            kernel: opencv::imgproc::get_structuring_element(
                opencv::imgproc::MORPH_RECT,
                Size::new(n, n),
                Point::new(-1, -1),
            )?,
            median_px: v.median_px as i32,
            area_px: v.whole_image_area_px,
            board_mask,
        })
    }

    /// Centroids (px, undistorted image) of the blobs of every colour.
    pub fn detect(&mut self, bgr: &Mat) -> Result<Vec<(String, [f64; 2])>, VisionError> {
        let mut out = Vec::new();
        for (name, windows) in &self.classes {
            let mut undistorted = Mat::default();
            opencv::calib3d::undistort_def(bgr, &mut undistorted, &self.k, &self.d)?;
            let mut hsv = Mat::default();
            opencv::imgproc::cvt_color_def(&undistorted, &mut hsv, opencv::imgproc::COLOR_BGR2HSV)?;
            let mut channels = Vector::<Mat>::new();
            opencv::core::split(&hsv, &mut channels)?;
            let mut v_eq = Mat::default();
            self.clahe.apply(&channels.get(2)?, &mut v_eq)?;
            channels.set(2, v_eq)?;
            let mut merged = Mat::default();
            opencv::core::merge(&channels, &mut merged)?;
            let mut masked = Mat::default();
            opencv::core::bitwise_and(&merged, &merged, &mut masked, &self.board_mask)?;
            let mut mask = Mat::zeros(bgr.rows(), bgr.cols(), opencv::core::CV_8UC1)?.to_mat()?;
            for w in windows {
                let mut part = Mat::default();
                opencv::core::in_range(
                    &masked,
                    &Scalar::new(f64::from(w.h[0]), f64::from(w.s[0]), f64::from(w.v[0]), 0.0),
                    &Scalar::new(f64::from(w.h[1]), f64::from(w.s[1]), f64::from(w.v[1]), 0.0),
                    &mut part,
                )?;
                let mut union = Mat::default();
                opencv::core::bitwise_or(&mask, &part, &mut union, &opencv::core::no_array())?;
                mask = union;
            }
            let mut smooth = Mat::default();
            opencv::imgproc::median_blur(&mask, &mut smooth, self.median_px)?;
            let mut open = Mat::default();
            opencv::imgproc::morphology_ex(
                &smooth,
                &mut open,
                opencv::imgproc::MORPH_OPEN,
                &self.kernel,
                Point::new(-1, -1),
                1,
                opencv::core::BORDER_CONSTANT,
                opencv::imgproc::morphology_default_border_value()?,
            )?;
            let mut contours = Vector::<Vector<Point>>::new();
            opencv::imgproc::find_contours(
                &open,
                &mut contours,
                opencv::imgproc::RETR_EXTERNAL,
                opencv::imgproc::CHAIN_APPROX_SIMPLE,
                Point::new(0, 0),
            )?;
            for c in contours.iter() {
                let a = opencv::imgproc::contour_area(&c, false)?;
                if !(self.area_px[0]..=self.area_px[1]).contains(&a) {
                    continue;
                }
                let m = opencv::imgproc::moments(&c, false)?;
                if m.m00 > 0.0 {
                    out.push((name.clone(), [m.m10 / m.m00, m.m01 / m.m00]));
                }
            }
        }
        Ok(out)
    }
}
