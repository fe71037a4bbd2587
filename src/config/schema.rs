//! The typed shape of `config/visarm.toml`. Unknown keys are refused everywhere so that a typo
//! never silently falls back to a default.

use crate::joint::Joint;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole rig.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub backend: Backend,
    pub joints: Joints,
    pub gripper: Gripper,
    /// Exactly five rows: q1..q5 (the analytic IK is written for this chain).
    pub dh: [DhRow; 5],
    pub ik: IkSettings,
    pub poses: Poses,
    /// TOML spells an empty array of tables by leaving out every `[[corrections]]`: absent is
    /// the one way to say "none", not a default standing in for a forgotten value.
    #[serde(default)]
    pub corrections: Vec<Correction>,
    pub safety: Safety,
    pub serial: Serial,
    pub camera: Camera,
    pub board: Board,
    pub colors: BTreeMap<String, ColorClass>,
    pub bins: BTreeMap<String, [f64; 3]>,
    pub motion: Motion,
    pub sort: SortPolicy,
    pub pick: super::Pick,
    pub vision: super::vision::Vision,
    /// How the board is registered (checkerboard or ArUco markers); the checkerboard with the
    /// shipped marker layout when absent (configs written before the markers).
    #[serde(default)]
    pub workspace: super::workspace::Workspace,
    /// `visarm calibrate-arm` (defaults when absent).
    #[serde(default)]
    pub calibration: super::calibration::ArmCalibration,
    /// The built-in simulator; absent in configs written for a real rig only (validation
    /// refuses `backend = "sim"` without it).
    #[serde(default)]
    pub sim: Option<Sim>,
    /// The operator console: steps, pacing, keys (defaults when absent).
    #[serde(default)]
    pub console: super::console::Console,
    /// Which firmware protocol the driver speaks, and our firmware's rig constants (the
    /// shipped values and the original protocol when absent).
    #[serde(default)]
    pub firmware: super::firmware::Firmware,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    Sim,
    Serial,
}

/// The six servo channels by their joint names.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Joints {
    pub base: JointConfig,
    pub shoulder: JointConfig,
    pub elbow: JointConfig,
    pub wrist_pitch: JointConfig,
    pub wrist_roll: JointConfig,
    pub gripper: JointConfig,
}

impl Joints {
    pub fn get(&self, joint: Joint) -> &JointConfig {
        match joint {
            Joint::Base => &self.base,
            Joint::Shoulder => &self.shoulder,
            Joint::Elbow => &self.elbow,
            Joint::WristPitch => &self.wrist_pitch,
            Joint::WristRoll => &self.wrist_roll,
            Joint::Gripper => &self.gripper,
        }
    }

    pub fn get_mut(&mut self, joint: Joint) -> &mut JointConfig {
        match joint {
            Joint::Base => &mut self.base,
            Joint::Shoulder => &mut self.shoulder,
            Joint::Elbow => &mut self.elbow,
            Joint::WristPitch => &mut self.wrist_pitch,
            Joint::WristRoll => &mut self.wrist_roll,
            Joint::Gripper => &mut self.gripper,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    pub channel: u8,
    pub offset_deg: f64,
    pub direction: i8,
    /// Servo scale, true joint deg per servo deg (ratio): joint = direction * gain * (servo -
    /// offset_deg). 1 when left out.
    #[serde(default = "unit_gain")]
    pub gain: f64,
    pub min_deg: f64,
    pub max_deg: f64,
}

fn unit_gain() -> f64 {
    1.0
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Gripper {
    pub open_deg: f64,
    pub closed_deg: f64,
    pub hold_deg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DhRow {
    pub a_mm: f64,
    pub alpha_deg: f64,
    pub d_mm: f64,
    pub theta_sign: i8,
    pub theta_offset_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IkSettings {
    pub pitch_min_deg: f64,
    pub pitch_max_deg: f64,
    pub pitch_step_deg: f64,
    pub fk_tolerance_mm: f64,
    pub wrist_roll_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Poses {
    pub home_deg: [f64; 5],
    pub survey_deg: [f64; 5],
}

/// "Add `add_deg` to `joint` when the target's `axis` coordinate is below/above a threshold."
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Correction {
    /// An arm joint (validation refuses the gripper).
    pub joint: Joint,
    pub add_deg: f64,
    pub axis: Axis,
    pub below_mm: Option<f64>,
    pub above_mm: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    pub max_step_deg: f64,
    pub max_segment_ms: u64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Serial {
    pub port: String,
    pub baud: u32,
    pub boot_timeout_ms: u64,
    /// Time from a reset to the sketch starting (the Uno's bootloader).
    pub bootloader_ms: u64,
    /// Time from the sketch starting (all channels to 0) to its `READY` banner.
    pub boot_banner_ms: u64,
    /// Pause between closing and reopening the port on a reconnect.
    pub reopen_pause_ms: u64,
    pub step_ms: u64,
    pub reply_margin_ms: u64,
    pub rx_buffer_bytes: usize,
    /// The Uno's transmit ring; a print that does not fit blocks the sketch (simulated device).
    pub tx_buffer_bytes: usize,
    /// The longest line the firmware's `String` can hold in the Uno's RAM (simulated device).
    pub line_capacity_bytes: usize,
    pub early_ready_ratio: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub width_px: u32,
    pub height_px: u32,
    pub fps: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// OpenCV order: k1, k2, p1, p2, k3.
    pub distortion: [f64; 5],
    pub mount: CameraMount,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraMount {
    /// DH frame the bracket is fixed to (1..=5).
    pub frame: usize,
    pub translation_mm: [f64; 3],
    pub rotation_rpy_deg: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Board {
    pub squares_x: u32,
    pub squares_y: u32,
    pub square_mm: f64,
    pub to_robot: BoardToRobot,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoardToRobot {
    pub rotation: [[f64; 3]; 3],
    pub translation_mm: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ColorClass {
    pub hsv: Vec<HsvRange>,
}

/// One inclusive OpenCV HSV window (H 0..=179, S and V 0..=255).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HsvRange {
    pub h: [u8; 2],
    pub s: [u8; 2],
    pub v: [u8; 2],
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    pub pick_z_mm: f64,
    pub approach_z_mm: f64,
    pub transit_z_mm: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SortPolicy {
    pub max_attempts: u32,
    pub verify_grasp: bool,
    /// At the approach point the wrist camera measures the cube's offset from the jaws and the
    /// target is corrected before the descent (false when absent: configs written before it).
    #[serde(default)]
    pub visual_servo: bool,
    /// How the visual servo measures and when it descends (the shipped values when absent).
    #[serde(default)]
    pub servo: super::servo::VisualServo,
}

/// `[sim]`: the simulated world, the arm's true error model, gripper physics and the renderer.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sim {
    pub seed: u64,
    pub cube_count: u32,
    pub cube_size_mm: f64,
    pub cube_mass_g: f64,
    pub cube_gap_mm: f64,
    pub bin_radius_mm: f64,
    /// Simulated time between two physics steps of the backend, ms.
    pub physics_tick_ms: u64,
    /// Which firmware the simulated Uno runs (the original when absent).
    #[serde(default)]
    pub firmware: super::firmware::SimFirmware,
    pub arm: SimArm,
    pub gripper: SimGripper,
    pub render: SimRender,
}

/// Assembly bias of q1..q5: the true joint angle is the servo angle minus the bias.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointBiasDeg {
    pub base: f64,
    pub shoulder: f64,
    pub elbow: f64,
    pub wrist_pitch: f64,
    pub wrist_roll: f64,
}

/// Servo scale of q1..q5 (true joint degrees per servo degree), 1 = exact.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointGain {
    pub base: f64,
    pub shoulder: f64,
    pub elbow: f64,
    pub wrist_pitch: f64,
    pub wrist_roll: f64,
}

impl Default for JointGain {
    fn default() -> Self {
        JointGain {
            base: 1.0,
            shoulder: 1.0,
            elbow: 1.0,
            wrist_pitch: 1.0,
            wrist_roll: 1.0,
        }
    }
}

impl JointGain {
    /// q1..q5 order.
    pub fn as_array(&self) -> [f64; 5] {
        [
            self.base,
            self.shoulder,
            self.elbow,
            self.wrist_pitch,
            self.wrist_roll,
        ]
    }
}

impl JointBiasDeg {
    /// q1..q5 order.
    pub fn as_array(&self) -> [f64; 5] {
        [
            self.base,
            self.shoulder,
            self.elbow,
            self.wrist_pitch,
            self.wrist_roll,
        ]
    }
}

/// Added to the `[[dh]]` rows 1..5 for the true arm: link lengths (mm) and twists (deg).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DhError {
    pub a_mm: [f64; 5],
    pub d_mm: [f64; 5],
    pub alpha_deg: [f64; 5],
}

/// The true camera bracket: `translation_mm` is added to `[camera.mount].translation_mm`
/// (mount-frame axes); `rotation_rpy_deg` turns the camera about its own optical centre
/// (its own axes, R = Rz(yaw) Ry(pitch) Rx(roll)) after the mount's rotation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MountError {
    pub translation_mm: [f64; 3],
    pub rotation_rpy_deg: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimArm {
    pub bias_deg: JointBiasDeg,
    /// Servo scale per joint: true joint = direction * gain * (servo - bias).
    #[serde(default)]
    pub gain: JointGain,
    /// The true DH table's differences from `[[dh]]`.
    #[serde(default)]
    pub dh_error: DhError,
    /// The true camera bracket's difference from `[camera.mount]`.
    #[serde(default)]
    pub mount_error: MountError,
    pub shoulder_compliance_deg_per_kg_m: f64,
    pub camera_mass_g: f64,
    pub backlash_deg: f64,
    pub deadband_deg: f64,
    pub joint_noise_deg: f64,
    pub servo_speed_deg_per_s: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimGripper {
    pub open_gap_mm: f64,
    pub pad_depth_mm: f64,
    pub finger_length_mm: f64,
    pub finger_width_mm: f64,
    pub finger_thickness_mm: f64,
    pub across_tol_mm: f64,
    pub along_tol_mm: f64,
    pub height_tol_mm: f64,
    pub yaw_tol_deg: f64,
    pub miss_push_mm: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimRender {
    pub light_level: f64,
    pub color_temperature_k: f64,
    pub light_azimuth_deg: f64,
    pub light_elevation_deg: f64,
    pub pixel_noise_sigma: f64,
    pub blur_passes: u32,
    pub distractors: bool,
    pub color_jitter: f64,
    pub table_bgr: [u8; 3],
    pub board_dark_bgr: [u8; 3],
    pub board_light_bgr: [u8; 3],
    pub paper_margin_mm: f64,
    pub jaw_bgr: [u8; 3],
    /// Print the `[workspace.aruco]` markers on the paper margin (off when absent).
    #[serde(default)]
    pub markers: bool,
}
