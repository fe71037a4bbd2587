//! The arm model the calibration identifies: what the camera's pose is for the servo angles
//! sent, given the joint offsets, servo gains, shoulder compliance, link lengths and camera
//! bracket. Pure: no I/O, no config reads beyond construction.

use crate::joint::{ArmJointsDeg, Joint};
use crate::kinematics::{DhChain, Payload, shoulder_sag_deg};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

/// One parameter the fit may estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Param {
    /// A joint's servo offset (servo minus joint angle at gain 1), deg.
    Offset(Joint),
    /// A joint's servo gain, true joint deg per servo deg (ratio).
    Gain(Joint),
    /// The shoulder's compliance, deg/(kg m).
    Compliance,
    /// Half a joint's gear play, deg: a joint last driven up stands this far below its
    /// servo, one last driven down this far above.
    HalfPlay(Joint),
    /// A DH link length `a` of row 1..=5, mm (index 0..=4).
    LinkA(usize),
    /// A DH link offset `d` of row 1..=5, mm (index 0..=4).
    LinkD(usize),
    /// A DH twist `alpha` of row 1..=5, deg (index 0..=4).
    Alpha(usize),
    /// The camera bracket: translation x, y, z (mm), then roll, pitch, yaw about the camera's
    /// own axes (deg), index 0..=5.
    Mount(usize),
}

impl Param {
    /// The parameter's name in reports (`base`, `gain.elbow`, `a_mm[2]`, `mount.roll_deg`).
    pub fn name(&self) -> String {
        const MOUNT: [&str; 6] = ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"];
        match self {
            Param::Offset(j) => j.key().to_string(),
            Param::Gain(j) => format!("gain.{}", j.key()),
            Param::HalfPlay(j) => format!("half_play_deg.{}", j.key()),
            Param::Compliance => "shoulder_compliance_deg_per_kg_m".to_string(),
            Param::LinkA(i) => format!("a_mm[{i}]"),
            Param::LinkD(i) => format!("d_mm[{i}]"),
            Param::Alpha(i) => format!("alpha_deg[{i}]"),
            Param::Mount(i) => format!("mount.{}", MOUNT.get(*i).copied().unwrap_or("?")),
        }
    }

    /// Finite-difference step in the parameter's own unit.
    pub fn step(&self) -> f64 {
        match self {
            Param::Gain(_) => 1e-5,
            Param::Compliance => 1e-2,
            _ => 1e-3,
        }
    }
}

/// Parameter values of the model; starts at the config's (nominal) values.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmParams {
    pub offset_deg: [f64; 5],
    pub gain: [f64; 5],
    pub half_play_deg: [f64; 5],
    pub compliance_deg_per_kg_m: f64,
    pub a_mm: [f64; 5],
    pub d_mm: [f64; 5],
    pub alpha_deg: [f64; 5],
    /// Bracket error: translation (mm), rotation roll/pitch/yaw about the camera axes (deg).
    pub mount_error: [f64; 6],
}

impl ArmParams {
    pub fn get(&self, p: Param) -> f64 {
        match p {
            Param::Offset(j) => self.offset_deg.get(j.index()).copied().unwrap_or(0.0),
            Param::Gain(j) => self.gain.get(j.index()).copied().unwrap_or(1.0),
            Param::HalfPlay(j) => self.half_play_deg.get(j.index()).copied().unwrap_or(0.0),
            Param::Compliance => self.compliance_deg_per_kg_m,
            Param::LinkA(i) => self.a_mm.get(i).copied().unwrap_or(0.0),
            Param::LinkD(i) => self.d_mm.get(i).copied().unwrap_or(0.0),
            Param::Alpha(i) => self.alpha_deg.get(i).copied().unwrap_or(0.0),
            Param::Mount(i) => self.mount_error.get(i).copied().unwrap_or(0.0),
        }
    }

    pub fn set(&mut self, p: Param, value: f64) {
        let slot = match p {
            Param::Offset(j) => self.offset_deg.get_mut(j.index()),
            Param::Gain(j) => self.gain.get_mut(j.index()),
            Param::HalfPlay(j) => self.half_play_deg.get_mut(j.index()),
            Param::Compliance => Some(&mut self.compliance_deg_per_kg_m),
            Param::LinkA(i) => self.a_mm.get_mut(i),
            Param::LinkD(i) => self.d_mm.get_mut(i),
            Param::Alpha(i) => self.alpha_deg.get_mut(i),
            Param::Mount(i) => self.mount_error.get_mut(i),
        };
        if let Some(s) = slot {
            *s = value;
        }
    }
}

/// What the model knows that the fit does not change.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModelFixed {
    /// The DH chain (its `a_mm`, `d_mm` and `alpha_deg` are replaced by [`ArmParams`]'s).
    pub chain: DhChain,
    /// Servo direction of q1..q5 (+1 or -1).
    pub direction: [f64; 5],
    /// The DH frame (1..=5) the camera is bolted to.
    pub mount_frame: usize,
    /// The camera in that frame, as drawn (`[camera.mount]`).
    pub mount: Isometry3<f64>,
    /// The camera's mass, kg (loads the shoulder).
    pub camera_mass_kg: f64,
    /// Robot = board_to_robot * board.
    pub board_to_robot: Isometry3<f64>,
    /// Board points whose pixels the fit compares (the inner corners), board frame, mm.
    pub board_points: Vec<Point3<f64>>,
    /// Pinhole fx, fy, cx, cy, px.
    pub pinhole: [f64; 4],
    /// The two jaw fingers as boxes in the tool frame (frame 5), when the calibration uses
    /// them as a second target: they ride on the wrist as the camera does, so where they
    /// appear pins the camera bracket against the tool, which the board alone cannot (the
    /// bracket's roll turns the camera as the wrist pitch offset does).
    pub fingers: Option<[Finger; 2]>,
}

/// One jaw finger: a box in the tool frame (frame 5), mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finger {
    pub centre_mm: Vector3<f64>,
    pub half_mm: Vector3<f64>,
}

/// A point measured on a finger's outline in a frame, undistorted pixel (pinhole), and the
/// finger (0 or 1) it belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawPoint {
    pub finger: usize,
    pub px: [f64; 2],
}

/// What one finger's outline counts as: its two long edges' positions and angles, as the
/// board's pose counts as six numbers however many corners it rests on.
const NUMBERS_PER_FINGER: f64 = 4.0;

/// One view: the servo angles the arm was sent (q1..q5 channels, deg, as the firmware got
/// them) and the board's pose the camera measured there.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    pub servo_deg: [f64; 5],
    /// How each joint last moved into the view: +1 up, -1 down, 0 unknown.
    pub approach: [f64; 5],
    /// Board point -> camera frame, as registered.
    pub board_in_camera: Isometry3<f64>,
    /// Points on the jaw fingers' outlines in the same frame (empty: not measured).
    pub jaws: Vec<JawPoint>,
}

impl ArmModelFixed {
    /// The true joint angles the model expects for servo angles `servo_deg` reached moving
    /// as `approach` says: with the direction, q = direction * gain * (servo - approach *
    /// half play - offset); then the shoulder's sag.
    pub fn joints(&self, p: &ArmParams, servo_deg: &[f64; 5], approach: &[f64; 5]) -> ArmJointsDeg {
        let mut q = [0.0; 5];
        for (i, qi) in q.iter_mut().enumerate() {
            let at = |a: &[f64; 5], d: f64| a.get(i).copied().unwrap_or(d);
            *qi = at(&self.direction, 1.0)
                * at(&p.gain, 1.0)
                * (at(servo_deg, 0.0)
                    - at(approach, 0.0) * at(&p.half_play_deg, 0.0)
                    - at(&p.offset_deg, 0.0));
        }
        let chain = self.chain_with(p);
        let camera = Payload {
            mass_kg: self.camera_mass_kg,
            frame: self.mount_frame,
            point_mm: self.mount_in_frame(p).translation.vector,
        };
        let sag = shoulder_sag_deg(&chain, &q, &[camera], p.compliance_deg_per_kg_m);
        if let Some(s) = q.get_mut(1) {
            *s += sag;
        }
        q
    }

    fn chain_with(&self, p: &ArmParams) -> DhChain {
        let mut chain = self.chain.clone();
        for (i, row) in chain.rows.iter_mut().enumerate() {
            let at = |v: &[f64; 5], d: f64| v.get(i).copied().unwrap_or(d);
            row.a_mm = at(&p.a_mm, row.a_mm);
            row.d_mm = at(&p.d_mm, row.d_mm);
            row.alpha_deg = at(&p.alpha_deg, row.alpha_deg);
        }
        chain
    }

    /// The camera in its mount frame with the bracket error.
    pub fn mount_in_frame(&self, p: &ArmParams) -> Isometry3<f64> {
        let [x, y, z, r, pi, yaw] = p.mount_error;
        Isometry3::from_parts(
            Translation3::from(self.mount.translation.vector + Vector3::new(x, y, z)),
            self.mount.rotation
                * UnitQuaternion::from_euler_angles(
                    r.to_radians(),
                    pi.to_radians(),
                    yaw.to_radians(),
                ),
        )
    }

    /// Camera-to-robot transform for servo angles `servo_deg` reached as `approach` says.
    pub fn camera_to_robot(
        &self,
        p: &ArmParams,
        servo_deg: &[f64; 5],
        approach: &[f64; 5],
    ) -> Isometry3<f64> {
        let q = self.joints(p, servo_deg, approach);
        let frames = self.chain_with(p).frames(&q);
        let frame = self
            .mount_frame
            .checked_sub(1)
            .and_then(|i| frames.get(i).copied())
            .unwrap_or_else(Isometry3::identity);
        frame * self.mount_in_frame(p)
    }

    /// The tool point (frame 5's origin, robot frame, mm) for servo angles `servo_deg`.
    pub fn tool_point(&self, p: &ArmParams, servo_deg: &[f64; 5]) -> Vector3<f64> {
        let q = self.joints(p, servo_deg, &[0.0; 5]);
        self.chain_with(p)
            .frames(&q)
            .get(4)
            .map_or_else(Vector3::zeros, |f| f.translation.vector)
    }

    /// Board point -> camera frame, as the model predicts it.
    pub fn board_in_camera(
        &self,
        p: &ArmParams,
        servo_deg: &[f64; 5],
        approach: &[f64; 5],
    ) -> Isometry3<f64> {
        self.camera_to_robot(p, servo_deg, approach).inverse() * self.board_to_robot
    }

    /// Pinhole pixel of a camera-frame point (no distortion: the fit compares two
    /// projections of the same points, where the lens cancels to first order).
    pub fn pixel(&self, p_cam: &Point3<f64>) -> [f64; 2] {
        let [fx, fy, cx, cy] = self.pinhole;
        let z = if p_cam.z.abs() < 1e-9 { 1e-9 } else { p_cam.z };
        [fx * p_cam.x / z + cx, fy * p_cam.y / z + cy]
    }

    /// The view's residuals, px: each board point's pixel as predicted minus as measured.
    pub fn residuals(&self, p: &ArmParams, view: &View, out: &mut Vec<f64>) {
        let predicted = self.board_in_camera(p, &view.servo_deg, &view.approach);
        for b in &self.board_points {
            let [u, v] = self.pixel(&(predicted * b));
            let [mu, mv] = self.pixel(&(view.board_in_camera * b));
            out.push(u - mu);
            out.push(v - mv);
        }
    }

    /// The fingers' outlines as the model predicts them in the image of a view (pinhole px,
    /// convex), `None` without fingers or with one behind the camera.
    pub fn finger_outlines(
        &self,
        p: &ArmParams,
        servo_deg: &[f64; 5],
        approach: &[f64; 5],
    ) -> Option<[Vec<[f64; 2]>; 2]> {
        let fingers = self.fingers?;
        let q = self.joints(p, servo_deg, approach);
        let frames = self.chain_with(p).frames(&q);
        let tool = *frames.get(4)?;
        let robot_to_camera = self.camera_to_robot(p, servo_deg, approach).inverse();
        let outline = |f: &Finger| -> Option<Vec<[f64; 2]>> {
            let mut px = Vec::with_capacity(8);
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        let corner = Point3::from(
                            f.centre_mm + f.half_mm.component_mul(&Vector3::new(sx, sy, sz)),
                        );
                        let c = robot_to_camera * (tool * corner);
                        if c.z <= 1.0 {
                            return None;
                        }
                        px.push(self.pixel(&c));
                    }
                }
            }
            Some(crate::vision::jaw_view::convex_hull(px))
        };
        let [a, b] = &fingers;
        Some([outline(a)?, outline(b)?])
    }

    /// The view's jaw residuals: each measured outline point's signed distance (px, outside
    /// positive) from its finger's predicted outline, weighed so that a finger's outline
    /// counts as a few numbers (as a board pose counts as six), not as its many points
    /// (`weighted`; unweighted: the distances themselves).
    pub fn jaw_residuals(&self, p: &ArmParams, view: &View, weighted: bool, out: &mut Vec<f64>) {
        // The board's rows are weighed by their count per pose number in the variance; the
        // jaw rows get the same per-number weight.
        let board_per_number = (self.board_points.len() as f64 * 2.0 / 6.0).max(1.0);
        self.jaw_rows(p, view, weighted.then_some(board_per_number), out);
    }

    /// The view's jaw rows: each measured outline point's signed distance (px) from its
    /// finger's predicted outline, with `per_number` each finger's points weighed together
    /// as `per_number` times its four numbers (without: the distances themselves).
    pub fn jaw_rows(
        &self,
        p: &ArmParams,
        view: &View,
        per_number: Option<f64>,
        out: &mut Vec<f64>,
    ) {
        if view.jaws.is_empty() {
            return;
        }
        let outlines = self.finger_outlines(p, &view.servo_deg, &view.approach);
        for finger in 0..2 {
            let n = view.jaws.iter().filter(|j| j.finger == finger).count();
            if n == 0 {
                continue;
            }
            let w = per_number.map_or(1.0, |k| (k * NUMBERS_PER_FINGER / n as f64).sqrt());
            let outline = outlines.as_ref().and_then(|o| o.get(finger));
            for j in view.jaws.iter().filter(|j| j.finger == finger) {
                // A finger behind the camera: a large residual, not a missing row.
                let d = outline.map_or(1e3, |o| crate::vision::jaw_view::signed_distance(o, j.px));
                out.push(w * d);
            }
        }
    }

    /// The numbers a view measures: six for the board's pose, four for each finger seen.
    pub fn numbers(view: &View) -> f64 {
        let fingers = (0..2)
            .filter(|f| view.jaws.iter().any(|j| j.finger == *f))
            .count();
        6.0 + NUMBERS_PER_FINGER * fingers as f64
    }

    /// How far the predicted camera is from the measured one: its centre (mm) and the angle
    /// between the two orientations (deg).
    pub fn camera_error(&self, p: &ArmParams, view: &View) -> (f64, f64) {
        let predicted = self.camera_to_robot(p, &view.servo_deg, &view.approach);
        let measured = self.board_to_robot * view.board_in_camera.inverse();
        let mm = (predicted.translation.vector - measured.translation.vector).norm();
        let deg = predicted.rotation.angle_to(&measured.rotation).to_degrees();
        (mm, deg)
    }
}
