//! Camera geometry as the vision needs it on top of the shared lens (`workspace::Lens`): the
//! intrinsics as OpenCV matrices, iterative point undistortion, poses from rvec/tvec, and rays
//! meeting planes.

use super::VisionError;
use crate::config::Camera;
use crate::workspace::Lens;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use opencv::core::{Mat, Point2f, Point3f, TermCriteria, Vector};
use opencv::prelude::*;

/// Iterations and residual of the iterative undistortion (normalised units).
const UNDISTORT_MAX_ITERATIONS: i32 = 40;
const UNDISTORT_EPS: f64 = 1e-10;

/// The lens with its camera matrix and distortion as OpenCV takes them.
#[derive(Debug, Clone)]
pub struct Intrinsics {
    pub lens: Lens,
    k: Mat,
    d: Mat,
    no_dist: Mat,
}

impl Intrinsics {
    pub fn from_config(c: &Camera) -> Result<Self, VisionError> {
        let k = Mat::from_slice_2d(&[
            [c.fx_px, 0.0, c.cx_px],
            [0.0, c.fy_px, c.cy_px],
            [0.0, 0.0, 1.0],
        ])?;
        let d = Mat::from_slice(&c.distortion)?.try_clone()?;
        let no_dist = Mat::from_slice(&[0.0f64; 5])?.try_clone()?;
        Ok(Intrinsics {
            lens: Lens::from_config(c),
            k,
            d,
            no_dist,
        })
    }

    /// The camera matrix.
    pub fn k(&self) -> &Mat {
        &self.k
    }

    /// Zero distortion: for points already undistorted to ideal pixels.
    pub fn no_dist(&self) -> &Mat {
        &self.no_dist
    }

    /// Distorted pixels to ideal (undistorted) pixels of the same camera matrix, iterating
    /// to convergence (plain `undistortPoints` stops after 5 rounds, >1.5 px off in the
    /// corners of this lens).
    pub fn undistort_px(&self, points: &[[f64; 2]]) -> Result<Vec<[f64; 2]>, VisionError> {
        if points.is_empty() {
            return Ok(Vec::new());
        }
        let src: Vector<Point2f> = points
            .iter()
            .map(|p| Point2f::new(p[0] as f32, p[1] as f32))
            .collect();
        let mut dst = Vector::<Point2f>::new();
        let criteria = TermCriteria::new(
            opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
            UNDISTORT_MAX_ITERATIONS,
            UNDISTORT_EPS,
        )?;
        opencv::calib3d::undistort_points_iter(
            &src,
            &mut dst,
            &self.k,
            &self.d,
            &Mat::default(),
            &self.k,
            criteria,
        )?;
        Ok(dst
            .iter()
            .map(|p| [f64::from(p.x), f64::from(p.y)])
            .collect())
    }

    /// Distorted pixel of a point in the camera's optical frame, `None` behind the camera.
    pub fn project(&self, p_cam: &Point3<f64>) -> Option<[f64; 2]> {
        self.lens.project(p_cam)
    }

    /// Ray direction (camera frame, z = 1) of an ideal pixel.
    pub fn ray(&self, ideal: [f64; 2]) -> Vector3<f64> {
        let l = &self.lens;
        Vector3::new(
            (ideal[0] - l.cx_px) / l.fx_px,
            (ideal[1] - l.cy_px) / l.fy_px,
            1.0,
        )
    }
}

/// Where the camera looks from, as `camera_from_board` (board point to camera frame).
pub type BoardPose = Isometry3<f64>;

/// rvec/tvec (OpenCV, board to camera) to an isometry.
pub fn pose_from_rt(rvec: &Mat, tvec: &Mat) -> Result<BoardPose, VisionError> {
    let r = vec3(rvec)?;
    let t = vec3(tvec)?;
    let rotation = UnitQuaternion::from_scaled_axis(r);
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// An isometry to rvec/tvec matrices (3 x 1, f64).
pub fn rt_from_pose(pose: &BoardPose) -> Result<(Mat, Mat), VisionError> {
    let r = pose.rotation.scaled_axis();
    let t = pose.translation.vector;
    let rvec = Mat::from_slice(&[r.x, r.y, r.z])?
        .reshape(1, 3)?
        .try_clone()?;
    let tvec = Mat::from_slice(&[t.x, t.y, t.z])?
        .reshape(1, 3)?
        .try_clone()?;
    Ok((rvec, tvec))
}

fn vec3(m: &Mat) -> Result<Vector3<f64>, VisionError> {
    let mut v = [0.0; 3];
    for (i, slot) in v.iter_mut().enumerate() {
        *slot = *m.at::<f64>(i as i32)?;
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// Board-frame points as OpenCV's object points.
pub fn object_points(points: &[Point3<f64>]) -> Vector<Point3f> {
    points
        .iter()
        .map(|p| Point3f::new(p.x as f32, p.y as f32, p.z as f32))
        .collect()
}

/// Where a camera ray through ideal pixel `ideal` meets the board-frame plane z = `z_board`,
/// in board coordinates; `None` when the ray runs parallel or the plane is behind the camera.
pub fn ray_on_board_plane(
    intrinsics: &Intrinsics,
    pose: &BoardPose,
    ideal: [f64; 2],
    z_board: f64,
) -> Option<Point3<f64>> {
    let inv = pose.inverse();
    let origin = inv * Point3::origin();
    let dir = inv.rotation * intrinsics.ray(ideal);
    if dir.z.abs() < 1e-12 {
        return None;
    }
    let t = (z_board - origin.z) / dir.z;
    (t > 0.0).then(|| origin + dir * t)
}

/// Board-frame z of the plane `height_mm` above the board, on the camera's side.
pub fn plane_above_board(pose: &BoardPose, height_mm: f64) -> f64 {
    let camera_z = (pose.inverse() * Point3::origin()).z;
    height_mm.copysign(camera_z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undistortion_inverts_the_projection_in_the_lens_corners() {
        let config = crate::config::shipped();
        let intr = Intrinsics::from_config(&config.camera).unwrap();
        // A point whose image lands near the top-left corner.
        let p = Point3::new(-0.68, -0.40, 1.0);
        let d = intr.project(&p).unwrap();
        assert!(d[0] < 40.0 && d[1] < 40.0, "{d:?}");
        let ideal = intr.undistort_px(&[d]).unwrap()[0];
        let l = &intr.lens;
        let want = [l.fx_px * p.x + l.cx_px, l.fy_px * p.y + l.cy_px];
        assert!(
            (ideal[0] - want[0]).abs() < 0.05 && (ideal[1] - want[1]).abs() < 0.05,
            "{ideal:?} vs {want:?}"
        );
    }

    #[test]
    fn a_ray_meets_the_plane_where_the_point_was() {
        let config = crate::config::shipped();
        let intr = Intrinsics::from_config(&config.camera).unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(-100.0, -50.0, 400.0),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 0.1),
        );
        let z = plane_above_board(&pose, 30.0);
        let p = Point3::new(40.0, 60.0, z);
        let px = intr.project(&(pose * p)).unwrap();
        let ideal = intr.undistort_px(&[px]).unwrap()[0];
        let hit = ray_on_board_plane(&intr, &pose, ideal, z).unwrap();
        assert!((hit - p).norm() < 0.05, "{hit} vs {p}");
        let (r, t) = rt_from_pose(&pose).unwrap();
        let back = pose_from_rt(&r, &t).unwrap();
        assert!((back.to_homogeneous() - pose.to_homogeneous()).abs().max() < 1e-9);
    }
}
