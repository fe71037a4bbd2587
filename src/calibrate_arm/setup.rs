//! The calibration's starting point from the config: the model as the config describes it,
//! the parameters `[calibration]` asks for, and the view settings.

use super::model::{ArmModelFixed, ArmParams, Finger, Param};
use super::views::ViewSettings;
use crate::config::Config;
use crate::joint::Joint;
use crate::kinematics::Arm;
use crate::workspace::BoardGeometry;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The fixed part of the model: the config's chain, directions, bracket, board and lens.
pub fn nominal(config: &Config) -> ArmModelFixed {
    let m = &config.camera.mount;
    let [tx, ty, tz] = m.translation_mm;
    let [r, p, y] = m.rotation_rpy_deg.map(f64::to_radians);
    let c = &config.camera;
    ArmModelFixed {
        chain: Arm::from_config(config).chain,
        direction: Joint::ARM.map(|j| f64::from(config.joints.get(j).direction)),
        mount_frame: m.frame,
        mount: Isometry3::from_parts(
            Translation3::new(tx, ty, tz),
            UnitQuaternion::from_euler_angles(r, p, y),
        ),
        camera_mass_kg: config.pick.camera_mass_g / 1000.0,
        board_to_robot: BoardGeometry::from_config(&config.board).to_robot,
        board_points: BoardGeometry::from_config(&config.board).corners(),
        pinhole: [c.fx_px, c.fy_px, c.cx_px, c.cy_px],
        fingers: config.calibration.jaws.enabled.then(|| fingers(config)),
    }
}

/// The jaw fingers, open, in the tool frame: each runs from the tool point along the
/// approach (z), across the closing direction (y) half the open gap out.
pub fn fingers(config: &Config) -> [Finger; 2] {
    let g = &config.vision.grasp;
    let gap = config.calibration.jaws.open_gap_mm;
    [-1.0, 1.0].map(|side| Finger {
        centre_mm: Vector3::new(
            0.0,
            side * (gap + g.finger_thickness_mm) / 2.0,
            g.finger_length_mm / 2.0,
        ),
        half_mm: Vector3::new(
            g.finger_width_mm / 2.0,
            g.finger_thickness_mm / 2.0,
            g.finger_length_mm / 2.0,
        ),
    })
}

/// The parameters as the config has them: its offsets and gains, `[pick]`'s compliance, the
/// `[[dh]]` link lengths and the bracket as drawn.
pub fn nominal_params(config: &Config) -> ArmParams {
    ArmParams {
        offset_deg: Joint::ARM.map(|j| config.joints.get(j).offset_deg),
        gain: Joint::ARM.map(|j| config.joints.get(j).gain),
        half_play_deg: [0.0; 5],
        compliance_deg_per_kg_m: config.pick.shoulder_compliance_deg_per_kg_m,
        a_mm: config.dh.map(|row| row.a_mm),
        d_mm: config.dh.map(|row| row.d_mm),
        alpha_deg: config.dh.map(|row| row.alpha_deg),
        mount_error: [0.0; 6],
    }
}

/// What `[calibration]` asks to estimate: the five joint offsets (the wrist roll's turns
/// nothing the camera on frame 4 sees: it is reported unobservable), then the optional
/// groups.
pub fn params_to_estimate(config: &Config) -> Vec<Param> {
    let c = &config.calibration;
    let mut out: Vec<Param> = Joint::ARM.into_iter().map(Param::Offset).collect();
    if c.estimate_gains {
        out.extend(
            [
                Joint::Base,
                Joint::Shoulder,
                Joint::Elbow,
                Joint::WristPitch,
            ]
            .map(Param::Gain),
        );
    }
    if c.estimate_play {
        out.extend(
            [
                Joint::Base,
                Joint::Shoulder,
                Joint::Elbow,
                Joint::WristPitch,
            ]
            .map(Param::HalfPlay),
        );
    }
    if c.estimate_compliance {
        out.push(Param::Compliance);
    }
    if c.estimate_dh {
        out.extend((0..5).flat_map(|i| [Param::LinkA(i), Param::LinkD(i), Param::Alpha(i)]));
    } else if c.estimate_links {
        out.extend([Param::LinkA(1), Param::LinkA(2)]);
    }
    if c.estimate_mount {
        out.extend((0..6).map(Param::Mount));
    }
    out
}

/// The view settings of `[calibration]`, the camera and the soft limits.
pub fn view_settings(config: &Config) -> ViewSettings {
    let c = &config.calibration;
    ViewSettings {
        count: (c.views + c.held_out_views) as usize,
        candidates: c.candidates as usize,
        span_deg: c.span_deg,
        roll_span_deg: c.roll_span_deg,
        margin_px: c.view_margin_px,
        image_px: [
            f64::from(config.camera.width_px),
            f64::from(config.camera.height_px),
        ],
        limits_deg: Arm::from_config(config).limits_deg,
        aim: c.aim,
    }
}
