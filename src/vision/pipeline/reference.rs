//! The colour detection the plain way: every stage over the board's whole bounding rectangle
//! with OpenCV's own HSV conversion, CLAHE, median and opening. `detect` must give the same
//! detections (tests compare); this is what it is measured against, not a path the rig uses.

use super::super::VisionError;
use super::super::color::region_values;
use super::super::cubes::{ClassRegion, Detection, MeasureScratch, Scene, measure_class};
use super::super::geometry::BoardPose;
use super::VisionPipeline;
use super::detect::{bgr_region, continuous_bgr, draw_mask};
use opencv::core::{Mat, Point, Rect, Scalar};
use opencv::prelude::*;

impl VisionPipeline {
    /// What `detect` gives, computed over the whole board rectangle (slower).
    pub fn detect_full_region(
        &mut self,
        bgr: &Mat,
        pose: Option<BoardPose>,
    ) -> Result<Vec<Detection>, VisionError> {
        let copy = continuous_bgr(bgr)?;
        let bgr = copy.as_ref().unwrap_or(bgr);
        let full = Rect::new(0, 0, bgr.cols(), bgr.rows());
        let (rect, mask) = match &pose {
            Some(p) => match self.board_outline(p, full)? {
                Some((rect, outline)) => {
                    let mut mask = Mat::default();
                    draw_mask(&mut mask, rect, &outline)?;
                    (rect, Some(mask))
                }
                None => return Ok(Vec::new()),
            },
            None => (full, None),
        };
        let region = Mat::roi(bgr, rect)?;
        let mut hsv = Mat::default();
        opencv::imgproc::cvt_color_def(&region, &mut hsv, opencv::imgproc::COLOR_BGR2HSV)?;
        let mut v_raw = Mat::default();
        opencv::core::extract_channel(&hsv, &mut v_raw, 2)?;
        let mut v_eq = Mat::default();
        self.clahe.apply(&v_raw, &mut v_eq)?;
        let mut labels = vec![0u8; rect.width as usize * rect.height as usize];
        let mask_bytes = match &mask {
            Some(m) => Some(m.data_bytes()?),
            None => None,
        };
        self.colors.label_image(
            hsv.data_bytes()?,
            v_eq.data_bytes()?,
            mask_bytes,
            &mut labels,
        );
        let labels = Mat::new_rows_cols_with_data(rect.height, rect.width, &labels)?;
        let scene = Scene {
            intrinsics: &self.intrinsics,
            pose,
            board_to_robot: self.board.to_robot,
            settings: &self.settings,
            workspace: self.board.outline(0.0),
        };
        let (mut out, mut hidden) = (Vec::new(), Vec::new());
        let mut scratch = MeasureScratch::default();
        let region = bgr_region(bgr, rect)?;
        let (v, lo) = region_values(&region);
        let (mut class, mut smooth, mut clean) = (Mat::default(), Mat::default(), Mat::default());
        for (i, name) in self.colors.names.iter().enumerate() {
            opencv::core::compare(
                &labels,
                &Scalar::all((i + 1) as f64),
                &mut class,
                opencv::core::CMP_EQ,
            )?;
            if opencv::core::count_non_zero(&class)? == 0 {
                continue;
            }
            opencv::imgproc::median_blur(&class, &mut smooth, self.settings.median_px as i32)?;
            opencv::imgproc::morphology_ex(
                &smooth,
                &mut clean,
                opencv::imgproc::MORPH_OPEN,
                &self.open_kernel,
                Point::new(-1, -1),
                1,
                opencv::core::BORDER_CONSTANT,
                opencv::imgproc::morphology_default_border_value()?,
            )?;
            let windows = self.colors.windows_of(i);
            let class = ClassRegion {
                color: name,
                windows: &windows,
                mask: clean.data_bytes()?,
                mask_rect: Rect::new(0, 0, rect.width, rect.height),
                region,
                v: &v,
                lo: &lo,
                hsv: self.colors.hsv(),
            };
            measure_class(&scene, &class, &mut scratch, &mut out, &mut hidden)?;
        }
        Ok(out)
    }
}
