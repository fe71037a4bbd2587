//! The grasp check from the survey pose: the jaws appear in a fixed region at the bottom of the
//! image; a held cube is a large saturated blob there, reaching the region's lower part, of
//! cube-like proportions and centred between the jaws (the jaws and the table are grey).

use super::VisionError;
use crate::config::GraspCheck;
use opencv::core::{Mat, Point, Rect, Vector};
use opencv::prelude::*;

/// What the check measured, for the log, and its verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GraspReading {
    pub held: bool,
    /// Area of the largest saturated blob in the region, px (0 when none).
    pub area_px: f64,
    /// Its bounding box: width over height.
    pub aspect: f64,
    /// Where its bottom lies, fraction of the region's height from the region's top.
    pub bottom_fraction: f64,
    /// Its centre's distance from the region's middle column, fraction of the region's width.
    pub centre_offset_fraction: f64,
    /// Why it does not count as held, when it does not.
    pub reason: Option<String>,
}

/// The region of a `width` x `height` image the check looks at.
pub fn grasp_roi(settings: &GraspCheck, width: i32, height: i32) -> Rect {
    let (w, h) = (f64::from(width), f64::from(height));
    let x0 = (settings.roi_cols[0] * w).floor() as i32;
    let x1 = (settings.roi_cols[1] * w).ceil().min(w) as i32;
    let y0 = (settings.roi_rows[0] * h).floor() as i32;
    let y1 = (settings.roi_rows[1] * h).ceil().min(h) as i32;
    Rect::new(x0, y0, (x1 - x0).max(1), (y1 - y0).max(1))
}

/// Runs the check on a BGR survey frame.
pub fn check_grasp(bgr: &Mat, settings: &GraspCheck) -> Result<GraspReading, VisionError> {
    let roi = grasp_roi(settings, bgr.cols(), bgr.rows());
    let region = Mat::roi(bgr, roi)?.try_clone()?;
    let mut hsv = Mat::default();
    opencv::imgproc::cvt_color_def(&region, &mut hsv, opencv::imgproc::COLOR_BGR2HSV)?;
    let mut sat = Mat::default();
    opencv::core::extract_channel(&hsv, &mut sat, 1)?;
    let mut mask = Mat::default();
    opencv::imgproc::threshold(
        &sat,
        &mut mask,
        f64::from(settings.saturation_min) - 1.0,
        255.0,
        opencv::imgproc::THRESH_BINARY,
    )?;
    let mut smooth = Mat::default();
    opencv::imgproc::median_blur(&mask, &mut smooth, settings.median_px as i32)?;
    let mut contours = Vector::<Vector<Point>>::new();
    opencv::imgproc::find_contours(
        &smooth,
        &mut contours,
        opencv::imgproc::RETR_EXTERNAL,
        opencv::imgproc::CHAIN_APPROX_SIMPLE,
        Point::new(0, 0),
    )?;
    let mut largest: Option<(f64, Vector<Point>)> = None;
    for c in contours.iter() {
        let a = opencv::imgproc::contour_area(&c, false)?;
        if largest.as_ref().is_none_or(|(b, _)| a > *b) {
            largest = Some((a, c));
        }
    }
    let Some((area_px, contour)) = largest else {
        return Ok(GraspReading {
            held: false,
            area_px: 0.0,
            aspect: 0.0,
            bottom_fraction: 0.0,
            centre_offset_fraction: 0.0,
            reason: Some("nothing saturated between the jaws".into()),
        });
    };
    let b = opencv::imgproc::bounding_rect(&contour)?;
    let aspect = f64::from(b.width) / f64::from(b.height.max(1));
    let bottom_fraction = f64::from(b.y + b.height) / f64::from(roi.height);
    let centre = f64::from(b.x) + f64::from(b.width) / 2.0;
    let centre_offset_fraction = (centre - f64::from(roi.width) / 2.0).abs() / f64::from(roi.width);
    let reason = if area_px < settings.min_area_px {
        Some(format!(
            "largest saturated blob {area_px:.0} px is below {} px",
            settings.min_area_px
        ))
    } else if !(settings.aspect_range[0]..=settings.aspect_range[1]).contains(&aspect) {
        Some(format!(
            "blob aspect {aspect:.2} is outside {}..{}",
            settings.aspect_range[0], settings.aspect_range[1]
        ))
    } else if bottom_fraction < settings.bottom_min_fraction {
        Some(format!(
            "blob ends at {bottom_fraction:.2} of the region, above {}",
            settings.bottom_min_fraction
        ))
    } else if centre_offset_fraction > settings.centre_tolerance_fraction {
        Some(format!(
            "blob centre {centre_offset_fraction:.2} of the width off the middle (at most {})",
            settings.centre_tolerance_fraction
        ))
    } else {
        None
    };
    Ok(GraspReading {
        held: reason.is_none(),
        area_px,
        aspect,
        bottom_fraction,
        centre_offset_fraction,
        reason,
    })
}
