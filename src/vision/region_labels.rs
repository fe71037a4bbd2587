//! Colour labels for a small part of a frame near the jaws, as the survey's detection labels
//! the board (HSV, V equalised by CLAHE, the colour table): the grasp check and the visual
//! servo's look both read them.

use super::VisionError;
use super::color::ColorTable;
use crate::config::Config;
use opencv::core::{Mat, Ptr, Rect, Size};
use opencv::imgproc::CLAHE;
use opencv::prelude::*;

/// The colour table and the CLAHE kept between frames.
pub struct RegionLabeller {
    pub colors: ColorTable,
    clahe: Ptr<CLAHE>,
}

impl RegionLabeller {
    pub fn new(config: &Config) -> Result<RegionLabeller, VisionError> {
        let tiles = config.vision.clahe_tiles as i32;
        Ok(RegionLabeller {
            colors: ColorTable::new(&config.colors),
            clahe: opencv::imgproc::create_clahe(
                config.vision.clahe_clip_limit,
                Size::new(tiles, tiles),
            )?,
        })
    }

    /// One colour label per pixel of `region` of the BGR frame `bgr`.
    pub fn labels(&mut self, bgr: &Mat, region: Rect) -> Result<Mat, VisionError> {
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

/// The box `(x0, y0, x1, y1)` (pixels) grown by `pad_px` on every side and cut to a `width` x
/// `height` frame; `None` when less than 2 x 2 pixels of it are left.
pub fn padded_rect(
    (x0, y0, x1, y1): (f64, f64, f64, f64),
    pad_px: f64,
    width: i32,
    height: i32,
) -> Option<Rect> {
    let clamp = |v: f64, hi: i32| (v.max(0.0) as i32).min(hi);
    let (rx0, ry0) = (
        clamp((x0 - pad_px).floor(), width),
        clamp((y0 - pad_px).floor(), height),
    );
    let (rx1, ry1) = (
        clamp((x1 + pad_px).ceil(), width),
        clamp((y1 + pad_px).ceil(), height),
    );
    (rx1 - rx0 >= 2 && ry1 - ry0 >= 2).then(|| Rect::new(rx0, ry0, rx1 - rx0, ry1 - ry0))
}
