//! Solid boxes (cubes, jaw fingers) ray-cast against the depth buffer, only inside each box's
//! projected bounding rectangle. Each face is lit once per frame: tops and sides differ.

use super::rays::RayTable;
use super::shading::Shading;
use crate::workspace::Lens;
use nalgebra::{Isometry3, Point3, Vector3};

/// Pixels added around a projected bounding rectangle (distortion between the corners).
const BOUNDS_MARGIN_PX: i64 = 3;
/// Points nearer the camera than this (its z, mm) are behind it for the bounds.
const NEAR_MM: f64 = 1.0;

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
    if let Some(b) = bounds(solid, camera, rays, camera_to_robot) {
        raster(solid, rays, camera_to_robot, shading, b, bgr, depth);
    }
}

/// Draws `solid` over the pixels `(u0, u1, v0, v1)` (inclusive) only.
fn raster(
    solid: &SolidBox,
    rays: &RayTable,
    camera_to_robot: &Isometry3<f64>,
    shading: &Shading,
    (u0, u1, v0, v1): (usize, usize, usize, usize),
    bgr: &mut [u8],
    depth: &mut [f32],
) {
    let w = rays.width_px;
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
    let corners: [Point3<f64>; 8] = std::array::from_fn(|corner| {
        let s = |bit: usize| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
        let local = Point3::new(
            s(0) * solid.half_mm.x,
            s(1) * solid.half_mm.y,
            s(2) * solid.half_mm.z,
        );
        robot_to_camera * (solid.pose * local)
    });
    // The part of the box in front of the camera: its corners there, and where its edges
    // cross the near plane. A box wholly behind the camera draws nothing (a camera looking
    // away from the table has most of the scene behind it: no pass over the whole frame).
    let mut visible: Vec<Point3<f64>> = corners.iter().copied().filter(|p| p.z > NEAR_MM).collect();
    if visible.is_empty() {
        return None;
    }
    if visible.len() < corners.len() {
        for (i, a) in corners.iter().enumerate() {
            for bit in 0..3 {
                let j = i | 1 << bit;
                let Some(b) = corners.get(j).filter(|_| j != i) else {
                    continue;
                };
                if (a.z > NEAR_MM) != (b.z > NEAR_MM) {
                    let t = (NEAR_MM - a.z) / (b.z - a.z);
                    visible.push(a + (b - a) * t);
                }
            }
        }
    }
    let mut lo = [i64::MAX; 2];
    let mut hi = [i64::MIN; 2];
    for p in visible {
        let z = p.z.max(NEAR_MM);
        let (mut x, mut y) = (p.x / z, p.y / z);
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
    let u0 = (lo[0] - BOUNDS_MARGIN_PX).max(0);
    let v0 = (lo[1] - BOUNDS_MARGIN_PX).max(0);
    let u1 = (hi[0] + BOUNDS_MARGIN_PX).min(w - 1);
    let v1 = (hi[1] + BOUNDS_MARGIN_PX).min(h - 1);
    (u0 <= u1 && v0 <= v1).then_some((u0 as usize, u1 as usize, v0 as usize, v1 as usize))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::workspace::Lens;
    use nalgebra::{Translation3, UnitQuaternion};

    /// A box drawn within its bounds and the same box over the whole frame, pixel for pixel.
    fn both_ways(solid: &SolidBox, lens: &Lens, rays: &RayTable) -> (Vec<u8>, Vec<u8>) {
        let shading = Shading::new(1.0, 6500.0, 30.0, 60.0);
        let (w, h) = (rays.width_px, rays.height_px);
        let cam = Isometry3::identity();
        let (mut a, mut da) = (vec![0u8; w * h * 3], vec![f32::INFINITY; w * h]);
        draw_box(solid, lens, rays, &cam, &shading, &mut a, &mut da);
        let (mut b, mut db) = (vec![0u8; w * h * 3], vec![f32::INFINITY; w * h]);
        raster(
            solid,
            rays,
            &cam,
            &shading,
            (0, w - 1, 0, h - 1),
            &mut b,
            &mut db,
        );
        (a, b)
    }

    #[test]
    fn a_box_behind_or_across_the_camera_draws_what_a_whole_frame_pass_draws() {
        let config = crate::config::shipped();
        let lens = Lens::from_config(&config.camera);
        let rays = RayTable::new(&lens);
        // A bar along the camera's z, turned a little: long enough to reach from behind the
        // camera into its view when it sits beside the camera.
        let cube = |x: f64, y: f64, z: f64, turn: f64| SolidBox {
            pose: Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(0.1 * turn, 0.05 * turn, turn),
            ),
            half_mm: Vector3::new(15.0, 10.0, 120.0),
            base_bgr: [40.0, 160.0, 220.0],
        };
        let mut drawn = 0;
        // In front, straddling the camera plane (near and off to a side), wholly behind.
        for (solid, expect_pixels) in [
            (cube(10.0, -5.0, 400.0, 0.3), true),
            (cube(60.0, 10.0, 40.0, 0.7), true),
            (cube(-50.0, -30.0, 20.0, 1.1), true),
            (cube(0.0, 0.0, -200.0, 0.4), false),
            (cube(500.0, 0.0, -20.0, 0.0), false),
        ] {
            let (bounded, whole) = both_ways(&solid, &lens, &rays);
            assert!(bounded == whole, "{:?}", solid.pose);
            let lit = whole.iter().filter(|&&v| v != 0).count();
            assert_eq!(lit > 0, expect_pixels, "{:?}: {lit}", solid.pose);
            drawn += usize::from(lit > 0);
        }
        assert_eq!(drawn, 3);
        let behind = cube(0.0, 0.0, -200.0, 0.4);
        assert!(bounds(&behind, &lens, &rays, &Isometry3::identity()).is_none());
    }
}
