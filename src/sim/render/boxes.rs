//! Solid boxes (cubes, jaw fingers) ray-cast against the depth buffer, only inside each box's
//! projected bounding rectangle. Each face is lit once per frame: tops and sides differ.

use super::rays::RayTable;
use super::shading::Shading;
use crate::workspace::Lens;
use nalgebra::{Isometry3, Point3, Vector3};

/// Pixels added around a projected bounding rectangle (distortion between the corners).
const BOUNDS_MARGIN_PX: i64 = 3;

/// A box to draw: its centre frame in the robot frame, half sizes and base colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidBox {
    pub pose: Isometry3<f64>,
    pub half_mm: Vector3<f64>,
    pub base_bgr: [f64; 3],
}

/// Draws `solid` into `bgr` where it is nearer than `depth`, updating `depth`.
pub fn draw_box(
    solid: &SolidBox,
    camera: &Lens,
    rays: &RayTable,
    camera_to_robot: &Isometry3<f64>,
    shading: &Shading,
    bgr: &mut [u8],
    depth: &mut [f32],
) {
    let w = rays.width_px;
    let Some((u0, u1, v0, v1)) = bounds(solid, camera, rays, camera_to_robot) else {
        return;
    };
    // Lit colour of each face: index 2 * axis + (normal along +axis).
    let faces: [[u8; 3]; 6] = std::array::from_fn(|i| {
        let axis = i / 2;
        let sign = if i % 2 == 1 { 1.0 } else { -1.0 };
        let n = solid.pose.rotation * (Vector3::ith(axis, 1.0) * sign);
        shading.lit(solid.base_bgr, shading.factor(&n))
    });
    let box_from_camera = solid.pose.inverse() * camera_to_robot;
    let o = box_from_camera.translation.vector.map(|v| v as f32);
    let rm = box_from_camera.rotation.to_rotation_matrix();
    let r = rm.matrix().map(|v| v as f32);
    let h = solid.half_mm.map(|v| v as f32);
    for v in v0..=v1 {
        // This row's pixels u0..=u1 in each buffer (the bounds lie inside the image).
        let (first, end) = (v * w + u0, v * w + u1 + 1);
        let (Some(xy_row), Some(depth_row), Some(bgr_row)) = (
            rays.xy.get(2 * first..2 * end),
            depth.get_mut(first..end),
            bgr.get_mut(3 * first..3 * end),
        ) else {
            continue;
        };
        let pixels = xy_row
            .chunks_exact(2)
            .zip(depth_row.iter_mut())
            .zip(bgr_row.chunks_exact_mut(3));
        for ((xy, depth_px), px) in pixels {
            let &[x, y] = xy else { continue };
            let d = [
                r.m11 * x + r.m12 * y + r.m13,
                r.m21 * x + r.m22 * y + r.m23,
                r.m31 * x + r.m32 * y + r.m33,
            ];
            let mut t_near = f32::NEG_INFINITY;
            let mut t_far = f32::INFINITY;
            let mut face = 0;
            let mut hit = true;
            for (a, ((&da, &oa), &ha)) in d.iter().zip(o.iter()).zip(h.iter()).enumerate() {
                if da.abs() < 1e-12 {
                    if oa.abs() > ha {
                        hit = false;
                        break;
                    }
                    continue;
                }
                let inv = 1.0 / da;
                let t1 = (-ha - oa) * inv;
                let t2 = (ha - oa) * inv;
                let (lo, hi) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                if lo > t_near {
                    t_near = lo;
                    // Entering through the face whose normal opposes the ray.
                    face = 2 * a + usize::from(da < 0.0);
                }
                t_far = t_far.min(hi);
            }
            if !hit || t_near > t_far || t_near <= 0.0 || t_near >= *depth_px {
                continue;
            }
            if let Some(colour) = faces.get(face) {
                *depth_px = t_near;
                px.copy_from_slice(colour);
            }
        }
    }
}

/// The pixel rectangle (inclusive) the box can cover, or `None` when it is off the image.
fn bounds(
    solid: &SolidBox,
    camera: &Lens,
    rays: &RayTable,
    camera_to_robot: &Isometry3<f64>,
) -> Option<(usize, usize, usize, usize)> {
    let (w, h) = (rays.width_px as i64, rays.height_px as i64);
    let robot_to_camera = camera_to_robot.inverse();
    let mut lo = [i64::MAX; 2];
    let mut hi = [i64::MIN; 2];
    let mut whole = false;
    for corner in 0..8 {
        let s = |bit: usize| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
        let local = Point3::new(
            s(0) * solid.half_mm.x,
            s(1) * solid.half_mm.y,
            s(2) * solid.half_mm.z,
        );
        let p = robot_to_camera * (solid.pose * local);
        if p.z <= 1.0 {
            whole = true;
            break;
        }
        let (mut x, mut y) = (p.x / p.z, p.y / p.z);
        if x * x + y * y > rays.r2_max {
            // Beyond the field of view the distortion polynomial folds back: pull the corner
            // onto the edge of the view, which the box then reaches.
            x = x.clamp(rays.x_range.0, rays.x_range.1);
            y = y.clamp(rays.y_range.0, rays.y_range.1);
        }
        let [u, v] = camera.project(&Point3::new(x, y, 1.0))?;
        lo = [lo[0].min(u.floor() as i64), lo[1].min(v.floor() as i64)];
        hi = [hi[0].max(u.ceil() as i64), hi[1].max(v.ceil() as i64)];
    }
    if whole {
        return Some((0, w as usize - 1, 0, h as usize - 1));
    }
    let u0 = (lo[0] - BOUNDS_MARGIN_PX).max(0);
    let v0 = (lo[1] - BOUNDS_MARGIN_PX).max(0);
    let u1 = (hi[0] + BOUNDS_MARGIN_PX).min(w - 1);
    let v1 = (hi[1] + BOUNDS_MARGIN_PX).min(h - 1);
    (u0 <= u1 && v0 <= v1).then_some((u0 as usize, u1 as usize, v0 as usize, v1 as usize))
}
