//! The pinhole camera with OpenCV's lens distortion (k1, k2, p1, p2, k3), its mount on the
//! wrist, and the per-pixel undistorted ray table computed once per intrinsics.

use crate::config::Camera;
use crate::joint::ArmJointsDeg;
use crate::kinematics::DhChain;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

/// Undistortion iterations when building the ray table (converges to ~1e-12 in the image).
const UNDISTORT_ITERATIONS: usize = 30;

#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// k1, k2, p1, p2, k3.
    pub dist: [f64; 5],
}

impl CameraModel {
    pub fn from_config(camera: &Camera) -> Self {
        CameraModel {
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

    /// Pixel of a point in the camera's optical frame (x right, y down, z forward), or `None`
    /// behind the camera.
    pub fn project(&self, p_cam: &Point3<f64>) -> Option<[f64; 2]> {
        if p_cam.z <= 1e-6 {
            return None;
        }
        let (xd, yd) = self.distort(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        Some([self.fx_px * xd + self.cx_px, self.fy_px * yd + self.cy_px])
    }

    /// Normalised undistorted coordinates of a pixel (inverse of the distortion).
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
    pub fn new(camera: &CameraModel) -> Self {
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

/// Camera optical frame relative to the DH frame it is bolted to, from `[camera.mount]`:
/// translation (mm) and roll, pitch, yaw (deg) about x, y, z, composed R = Rz(yaw) Ry(pitch)
/// Rx(roll).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraMount {
    pub frame: usize,
    pub in_frame: Isometry3<f64>,
}

impl CameraMount {
    pub fn from_config(camera: &Camera) -> Self {
        let [tx, ty, tz] = camera.mount.translation_mm;
        let [r, p, y] = camera.mount.rotation_rpy_deg.map(f64::to_radians);
        CameraMount {
            frame: camera.mount.frame,
            in_frame: Isometry3::from_parts(
                Translation3::new(tx, ty, tz),
                UnitQuaternion::from_euler_angles(r, p, y),
            ),
        }
    }

    /// Camera-to-robot transform for joint angles `q` (use the true ones to render).
    pub fn camera_to_robot(&self, chain: &DhChain, q: &ArmJointsDeg) -> Isometry3<f64> {
        // Validation keeps the mount frame within 1..=5; a hand-built 0 means the base.
        let mount = self
            .frame
            .checked_sub(1)
            .and_then(|i| chain.frames(q).get(i).copied())
            .unwrap_or_else(Isometry3::identity);
        mount * self.in_frame
    }
}
