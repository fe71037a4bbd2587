//! Where the jaws, a cube held between them and the board's cubes appear in the wrist camera's
//! image for given joint angles: FK, the camera mount and the lens, no image. The grasp check
//! measures the frame against these outlines.
//!
//! The camera rides on frame 4 and the jaws on frame 5, so where a held cube appears depends on
//! the wrist roll alone: biases and sag of the other joints move camera and jaws together.

use crate::config::Config;
use crate::joint::ArmJointsDeg;
use crate::kinematics::DhChain;
use crate::workspace::{CameraMount, Lens};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// One finger tip: where the tip face's centre and its outline appear (either may be behind
/// the camera).
pub type Finger = (Option<[f64; 2]>, Option<Outline>);

/// A convex outline in the image, distorted pixels, counter-clockwise or clockwise.
pub type Outline = Vec<[f64; 2]>;

/// The geometry the grasp check predicts the image from.
#[derive(Debug, Clone, PartialEq)]
pub struct JawView {
    pub lens: Lens,
    chain: DhChain,
    mount: CameraMount,
    /// The jaw centre beyond the tool point along the approach, mm.
    pad_depth_mm: f64,
    cube_mm: f64,
    finger_width_mm: f64,
    finger_thickness_mm: f64,
    finger_length_mm: f64,
    along_tolerance_mm: f64,
    height_tolerance_mm: f64,
    offset_step_mm: f64,
    /// A turn of the camera about its own centre beyond the mount (what the visual servo's
    /// look finds from the jaw tips); none by default.
    camera_turn: UnitQuaternion<f64>,
}

impl JawView {
    pub fn from_config(config: &Config) -> JawView {
        let g = &config.vision.grasp;
        JawView {
            lens: Lens::from_config(&config.camera),
            chain: DhChain { rows: config.dh },
            mount: CameraMount::from_config(&config.camera.mount),
            pad_depth_mm: config.pick.pad_depth_mm,
            cube_mm: config.vision.cube_size_mm,
            finger_width_mm: g.finger_width_mm,
            finger_thickness_mm: g.finger_thickness_mm,
            finger_length_mm: g.finger_length_mm,
            along_tolerance_mm: g.along_tolerance_mm,
            height_tolerance_mm: g.height_tolerance_mm,
            offset_step_mm: g.offset_step_mm,
            camera_turn: UnitQuaternion::identity(),
        }
    }

    /// This view with the camera turned `turn` about its own centre (its optical axes) beyond
    /// the mount.
    pub fn with_camera_turn(&self, turn: UnitQuaternion<f64>) -> JawView {
        JawView {
            camera_turn: turn,
            ..self.clone()
        }
    }

    /// Robot frame to the camera's optical frame, for joints `q`.
    fn camera_from_robot(&self, q: &ArmJointsDeg) -> Isometry3<f64> {
        (self.mount.camera_to_robot(&self.chain, q)
            * Isometry3::from_parts(Translation3::identity(), self.camera_turn))
        .inverse()
    }

    /// The jaw frame (the pads' centre; y closes, x along the faces, z the approach).
    fn jaws(&self, q: &ArmJointsDeg) -> Isometry3<f64> {
        self.chain.frames(q)[4] * Translation3::new(0.0, 0.0, self.pad_depth_mm)
    }

    /// Outline of a box (`pose`: its centre in the robot frame, `half_mm`: half its sides),
    /// `None` when a corner is behind the camera.
    fn box_outline(
        &self,
        camera: &Isometry3<f64>,
        pose: &Isometry3<f64>,
        half_mm: Vector3<f64>,
    ) -> Option<Outline> {
        let mut px = Vec::with_capacity(8);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let corner = Point3::new(sx * half_mm.x, sy * half_mm.y, sz * half_mm.z);
                    px.push(self.lens.project(&(camera * (pose * corner)))?);
                }
            }
        }
        Some(convex_hull(px))
    }

    /// A cube held between the jaws at `q`, its centre `along_mm` along the jaw faces and
    /// `height_mm` along the approach from the jaw centre (the jaws centre it across and
    /// square it to their faces).
    pub fn held_cube(&self, q: &ArmJointsDeg, along_mm: f64, height_mm: f64) -> Option<Outline> {
        let pose = self.jaws(q) * Translation3::new(along_mm, 0.0, height_mm);
        let half = Vector3::repeat(self.cube_mm / 2.0);
        self.box_outline(&self.camera_from_robot(q), &pose, half)
    }

    /// The offsets of a held cube the check tries, mm (along, height): the nominal first.
    pub fn offsets_mm(&self) -> Vec<(f64, f64)> {
        let steps = |tol: f64| {
            let n = (tol / self.offset_step_mm).floor() as i32;
            (-n..=n)
                .map(|k| f64::from(k) * self.offset_step_mm)
                .collect::<Vec<f64>>()
        };
        let mut out = vec![(0.0, 0.0)];
        for a in steps(self.along_tolerance_mm) {
            for h in steps(self.height_tolerance_mm) {
                if (a, h) != (0.0, 0.0) {
                    out.push((a, h));
                }
            }
        }
        out
    }

    /// The two fingers `gap_mm` apart at `q`: the camera's pose, a finger's half size and
    /// each finger's centre pose (robot frame).
    fn finger_poses(
        &self,
        q: &ArmJointsDeg,
        gap_mm: f64,
    ) -> (Isometry3<f64>, Vector3<f64>, [Isometry3<f64>; 2]) {
        let tool = self.chain.frames(q)[4];
        let half = Vector3::new(
            self.finger_width_mm / 2.0,
            self.finger_thickness_mm / 2.0,
            self.finger_length_mm / 2.0,
        );
        let pose = |side: f64| {
            let across = side * (gap_mm + self.finger_thickness_mm) / 2.0;
            tool * Translation3::new(0.0, across, self.finger_length_mm / 2.0)
        };
        (self.camera_from_robot(q), half, [pose(-1.0), pose(1.0)])
    }

    /// The two fingers closed on a cube, as outlines (either may be behind the camera).
    pub fn fingers(&self, q: &ArmJointsDeg) -> Vec<Outline> {
        let (camera, half, poses) = self.finger_poses(q, self.cube_mm);
        poses
            .iter()
            .filter_map(|pose| self.box_outline(&camera, pose, half))
            .collect()
    }

    /// The two fingers open `gap_mm` apart: each one's tip (the centre of its far face) and
    /// outline.
    pub fn open_fingers(&self, q: &ArmJointsDeg, gap_mm: f64) -> Vec<Finger> {
        let (camera, half, poses) = self.finger_poses(q, gap_mm);
        poses
            .iter()
            .map(|pose| {
                let tip = pose * Point3::new(0.0, 0.0, half.z);
                (
                    self.lens.project(&(camera * tip)),
                    self.box_outline(&camera, pose, half),
                )
            })
            .collect()
    }

    /// The cube the jaws at `q` are exactly over, its centre at `in_jaws_mm` in the jaw frame
    /// (about the approach distance beyond the jaw centre), moved `shift_mm` (robot x, y, z)
    /// and turned `yaw_deg` about the vertical (the visual servo's prediction).
    /// Camera and jaws ride together, so where it appears depends on the wrist roll and the
    /// jaws' tilt, not on where FK puts the arm.
    pub fn cube_ahead(
        &self,
        q: &ArmJointsDeg,
        in_jaws_mm: [f64; 3],
        shift_mm: [f64; 3],
        yaw_deg: f64,
    ) -> Option<Outline> {
        let [x, y, z] = in_jaws_mm;
        let centre = self.jaws(q) * Point3::new(x, y, z);
        let pose = Isometry3::from_parts(
            Translation3::new(
                centre.x + shift_mm[0],
                centre.y + shift_mm[1],
                centre.z + shift_mm[2],
            ),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
        );
        let half = Vector3::repeat(self.cube_mm / 2.0);
        self.box_outline(&self.camera_from_robot(q), &pose, half)
    }

    /// A cube resting on the board with its top face centred at `top_mm` (robot frame), turned
    /// `yaw_deg` about the vertical.
    pub fn board_cube(&self, q: &ArmJointsDeg, top_mm: [f64; 3], yaw_deg: f64) -> Option<Outline> {
        let half = self.cube_mm / 2.0;
        let pose = Isometry3::from_parts(
            Translation3::new(top_mm[0], top_mm[1], top_mm[2] - half),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
        );
        self.box_outline(&self.camera_from_robot(q), &pose, Vector3::repeat(half))
    }
}

/// The bounding box of an outline: x0, y0, x1, y1.
pub fn bounds(outline: &Outline) -> (f64, f64, f64, f64) {
    outline.iter().fold(
        (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ),
        |(x0, y0, x1, y1), p| (x0.min(p[0]), y0.min(p[1]), x1.max(p[0]), y1.max(p[1])),
    )
}

/// Whether `p` lies inside the convex outline (on its edge counts).
pub fn contains(outline: &Outline, p: [f64; 2]) -> bool {
    if outline.len() < 3 {
        return false;
    }
    let mut sign = 0.0f64;
    for (a, b) in outline.iter().zip(outline.iter().cycle().skip(1)) {
        let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        if cross != 0.0 {
            if sign != 0.0 && cross.signum() != sign {
                return false;
            }
            sign = cross.signum();
        }
    }
    true
}

/// Signed distance of `p` from the convex outline `o`'s boundary, px: positive outside.
pub fn signed_distance(o: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let mut nearest = f64::INFINITY;
    for (a, b) in o.iter().zip(o.iter().cycle().skip(1)) {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (ex, ey) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
        nearest = nearest.min((ex * ex + ey * ey).sqrt());
    }
    if contains(&o.to_vec(), p) {
        -nearest
    } else {
        nearest
    }
}

/// The convex hull of `points` (Andrew's monotone chain), counter-clockwise in image axes.
pub fn convex_hull(mut points: Vec<[f64; 2]>) -> Outline {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(points.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in ordered {
            while hull.len() >= start + 2
                && hull
                    .get(hull.len() - 2)
                    .zip(hull.last())
                    .is_some_and(|(&o, &a)| cross(o, a, p) <= 0.0)
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hull_keeps_the_corners_and_contains_its_inside() {
        let hull = convex_hull(vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [5.0, 5.0],
            [10.0, 10.0],
            [0.0, 10.0],
        ]);
        assert_eq!(hull.len(), 4, "{hull:?}");
        assert!(contains(&hull, [5.0, 5.0]) && contains(&hull, [10.0, 5.0]));
        assert!(!contains(&hull, [10.5, 5.0]) && !contains(&hull, [-0.1, 0.0]));
    }

    #[test]
    fn where_a_held_cube_appears_depends_on_the_wrist_roll_only() {
        let config = crate::config::shipped();
        let view = JawView::from_config(&config);
        let a = view
            .held_cube(&[0.0, 10.0, 40.0, 80.0, 20.0], 0.0, 0.0)
            .unwrap();
        let b = view
            .held_cube(&[30.0, -20.0, 60.0, 50.0, 20.0], 0.0, 0.0)
            .unwrap();
        let c = view
            .held_cube(&[0.0, 10.0, 40.0, 80.0, 50.0], 0.0, 0.0)
            .unwrap();
        let same = |x: &Outline, y: &Outline| {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|(p, r)| (p[0] - r[0]).abs() < 1e-6 && (p[1] - r[1]).abs() < 1e-6)
        };
        assert!(same(&a, &b), "{a:?} vs {b:?}");
        assert!(!same(&a, &c), "the roll turns the cube in the image");
    }
}
