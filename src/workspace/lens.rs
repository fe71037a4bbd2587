//! The wrist camera's lens: a pinhole (`fx`, `fy`, `cx`, `cy`) with OpenCV's radial and
//! tangential distortion (k1, k2, p1, p2, k3), from `[camera]`. The simulator renders through
//! it and the vision measures through it: one projection for both.

use crate::config::Camera;
use nalgebra::Point3;

/// Nearer than this in front of the lens (camera z, mm) a point has no pixel.
const MIN_DEPTH_MM: f64 = 1e-6;
/// Undistortion iterations (converges to ~1e-12 in the image for the shipped lens).
const UNDISTORT_ITERATIONS: usize = 30;

#[derive(Debug, Clone, PartialEq)]
pub struct Lens {
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// k1, k2, p1, p2, k3.
    pub dist: [f64; 5],
}

impl Lens {
    pub fn from_config(camera: &Camera) -> Self {
        Lens {
            width_px: camera.width_px,
            height_px: camera.height_px,
            fx_px: camera.fx_px,
            fy_px: camera.fy_px,
            cx_px: camera.cx_px,
            cy_px: camera.cy_px,
            dist: camera.distortion,
        }
    }

    /// The 3x3 camera matrix, row by row.
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        [
            [self.fx_px, 0.0, self.cx_px],
            [0.0, self.fy_px, self.cy_px],
            [0.0, 0.0, 1.0],
        ]
    }

    /// Distorts normalised image coordinates (OpenCV's model).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = self.dist;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        (
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    /// Distorted pixel of a point in the camera's optical frame (x right, y down, z forward),
    /// or `None` behind the camera.
    pub fn project(&self, p_cam: &Point3<f64>) -> Option<[f64; 2]> {
        if p_cam.z <= MIN_DEPTH_MM {
            return None;
        }
        let (xd, yd) = self.distort(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        Some([self.fx_px * xd + self.cx_px, self.fy_px * yd + self.cy_px])
    }

    /// Normalised undistorted coordinates of a pixel (the distortion inverted by iteration).
    pub fn undistort_pixel(&self, u: f64, v: f64) -> (f64, f64) {
        let xd = (u - self.cx_px) / self.fx_px;
        let yd = (v - self.cy_px) / self.fy_px;
        let (mut x, mut y) = (xd, yd);
        for _ in 0..UNDISTORT_ITERATIONS {
            let (dx, dy) = self.distort(x, y);
            x += xd - dx;
            y += yd - dy;
        }
        (x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undistorting_a_projected_pixel_gives_the_point_back() {
        let lens = Lens::from_config(&crate::config::shipped().camera);
        // Near the image's corner, where the distortion is strongest.
        let p = Point3::new(-0.68, -0.40, 1.0);
        let [u, v] = lens.project(&p).unwrap();
        assert!(u < 40.0 && v < 40.0, "{u} {v}");
        let (x, y) = lens.undistort_pixel(u, v);
        assert!((x - p.x).abs() < 1e-9 && (y - p.y).abs() < 1e-9, "{x} {y}");
        assert!(lens.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
    }
}
