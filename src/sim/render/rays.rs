//! The per-pixel undistorted ray table: for every pixel of the lens, its ray, computed once
//! per intrinsics so the renderer's table pass is one ray-plane intersection per pixel.

use crate::workspace::Lens;

/// For every pixel centre (u, v integers, row-major), its undistorted normalised ray (x, y, 1).
#[derive(Debug, Clone, PartialEq)]
pub struct RayTable {
    pub width_px: usize,
    pub height_px: usize,
    /// x, y interleaved.
    pub xy: Vec<f32>,
    /// Largest r^2 = x^2 + y^2 of any pixel: beyond it the distortion polynomial is not used.
    pub r2_max: f64,
    /// Extremes of the rays' x and y over the image.
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
}

impl RayTable {
    pub fn new(camera: &Lens) -> Self {
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let mut xy = Vec::with_capacity(w * h * 2);
        let mut r2_max: f64 = 0.0;
        let mut x_range = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y_range = (f64::INFINITY, f64::NEG_INFINITY);
        for v in 0..h {
            for u in 0..w {
                let (x, y) = camera.undistort_pixel(u as f64, v as f64);
                r2_max = r2_max.max(x * x + y * y);
                x_range = (x_range.0.min(x), x_range.1.max(x));
                y_range = (y_range.0.min(y), y_range.1.max(y));
                xy.push(x as f32);
                xy.push(y as f32);
            }
        }
        RayTable {
            width_px: w,
            height_px: h,
            xy,
            r2_max,
            x_range,
            y_range,
        }
    }
}
