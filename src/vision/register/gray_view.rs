//! A grey image as bytes for fast sampling, and the contrast of a chessboard corner.

use crate::vision::VisionError;
use crate::vision::subpix::GrayBytes;
use opencv::core::Mat;
use opencv::prelude::*;

/// A grey image as bytes, for fast sampling.
pub(super) struct GrayView<'a> {
    bytes: &'a [u8],
    width: i64,
    height: i64,
}

impl<'a> GrayView<'a> {
    pub(super) fn new(gray: &'a Mat) -> Result<Self, VisionError> {
        if !gray.is_continuous() || gray.typ() != opencv::core::CV_8UC1 {
            return Err(VisionError::Frame(
                "registration needs a continuous 8-bit grey image".into(),
            ));
        }
        Ok(GrayView {
            bytes: gray.data_bytes()?,
            width: i64::from(gray.cols()),
            height: i64::from(gray.rows()),
        })
    }

    /// The bytes, for the sub-pixel corner refinement.
    pub(super) fn bytes(&self) -> GrayBytes<'a> {
        GrayBytes {
            bytes: self.bytes,
            width: self.width.max(0) as usize,
            height: self.height.max(0) as usize,
        }
    }

    /// Mean of the 3 x 3 patch around (u, v); `None` outside the image.
    pub(super) fn mean3(&self, u: f64, v: f64) -> Option<f64> {
        let (cu, cv) = (u.round() as i64, v.round() as i64);
        if cu < 1 || cv < 1 || cu >= self.width - 1 || cv >= self.height - 1 {
            return None;
        }
        let mut sum = 0u32;
        for dv in -1..=1 {
            let row = ((cv + dv) * self.width + cu - 1) as usize;
            for b in self.bytes.get(row..row + 3)? {
                sum += u32::from(*b);
            }
        }
        Some(f64::from(sum) / 9.0)
    }
}

/// Corner contrast at `at` with diagonal offsets `d` (+x+y, -x-y, +x-y, -x+y): the darkest
/// sample that should be light minus the brightest that should be dark (`dark`, same order).
/// A saddle has two dark quadrants, a dark square's corner on the board's rim one.
pub(super) fn contrast_at(
    view: &GrayView<'_>,
    d: &[[f64; 2]; 4],
    dark: &[bool; 4],
    at: [f64; 2],
) -> f64 {
    let (mut darkest_light, mut brightest_dark) = (f64::INFINITY, f64::NEG_INFINITY);
    for (o, is_dark) in d.iter().zip(dark) {
        let Some(v) = view.mean3(at[0] + o[0], at[1] + o[1]) else {
            return f64::NEG_INFINITY;
        };
        if *is_dark {
            brightest_dark = brightest_dark.max(v);
        } else {
            darkest_light = darkest_light.min(v);
        }
    }
    darkest_light - brightest_dark
}
