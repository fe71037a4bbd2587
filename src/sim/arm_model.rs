//! The arm's truth: servo angles in, true joint angles out. Per-joint assembly bias and servo
//! scale (true = direction * gain * (servo - bias)), its true links (`true_geometry`), a shoulder that sags under the gravity torque of the camera and a held cube
//! (so the sag grows with load and reach), servo deadband, gear backlash, a slew-rate limit and
//! joint noise; the gripper servo stalls when commanded closed on a cube.

use super::rng::SimRng;
use crate::config::{Config, JointBiasDeg, Sim};
use crate::joint::{ArmJointsDeg, Joint};
use crate::kinematics::{DhChain, Payload, shoulder_sag_deg};
use crate::servo::ServoMap;
use crate::servo::codec::{CHANNELS, Channel};
use nalgebra::{Isometry3, Vector3};

/// Random-stream tag of joint noise.
const NOISE_STREAM: u64 = 2;

/// Everything the error model needs, from the config.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    pub chain: DhChain,
    /// Channel of each joint in [`Joint::ALL`] order.
    pub channel: [Channel; 6],
    /// Servo turns with (+1) or against (-1) each joint, [`Joint::ALL`] order.
    pub direction: [f64; 6],
    pub bias_deg: [f64; 5],
    /// Servo scale of q1..q5: true joint = direction * gain * (servo - bias).
    pub gain: [f64; 5],
    pub shoulder_compliance_deg_per_kg_m: f64,
    pub camera_mass_kg: f64,
    /// The camera's mass centre, in its mount frame's coordinates.
    pub camera_frame: usize,
    pub camera_in_frame_mm: Vector3<f64>,
    pub cube_mass_kg: f64,
    /// A held cube's centre in frame 5 (the pads' centre).
    pub cube_in_tool_mm: Vector3<f64>,
    pub backlash_deg: f64,
    pub deadband_deg: f64,
    pub joint_noise_deg: f64,
    pub servo_speed_deg_per_s: f64,
    pub gripper: super::grasp::GripperGeometry,
}

impl ArmModel {
    pub fn from_config(config: &Config, sim: &Sim) -> ArmModel {
        let a = &sim.arm;
        let b = a.bias_deg;
        let mount = super::true_geometry::true_mount(config);
        ArmModel {
            chain: super::true_geometry::true_chain(config),
            channel: Joint::ALL.map(|j| ServoMap::from_config(config).channel(j)),
            direction: Joint::ALL.map(|j| f64::from(config.joints.get(j).direction)),
            bias_deg: b.as_array(),
            gain: a.gain.as_array(),
            shoulder_compliance_deg_per_kg_m: a.shoulder_compliance_deg_per_kg_m,
            camera_mass_kg: a.camera_mass_g / 1000.0,
            camera_frame: config.camera.mount.frame,
            camera_in_frame_mm: mount.in_frame.translation.vector,
            cube_mass_kg: sim.cube_mass_g / 1000.0,
            cube_in_tool_mm: Vector3::new(0.0, 0.0, sim.gripper.pad_depth_mm),
            backlash_deg: a.backlash_deg,
            deadband_deg: a.deadband_deg,
            joint_noise_deg: a.joint_noise_deg,
            servo_speed_deg_per_s: a.servo_speed_deg_per_s,
            gripper: super::grasp::GripperGeometry::from_config(config, sim),
        }
    }

    /// Replaces the assembly bias (e.g. from `--sim-bias`).
    pub fn with_bias(mut self, bias: JointBiasDeg) -> ArmModel {
        self.bias_deg = [
            bias.base,
            bias.shoulder,
            bias.elbow,
            bias.wrist_pitch,
            bias.wrist_roll,
        ];
        self
    }

    /// Shoulder sag (deg, added to q2) for unsagged joint angles `q`, from the true camera and,
    /// when holding, cube masses.
    pub fn shoulder_sag_deg(&self, q: &ArmJointsDeg, holding: bool) -> f64 {
        let camera = Payload {
            mass_kg: self.camera_mass_kg,
            frame: self.camera_frame,
            point_mm: self.camera_in_frame_mm,
        };
        let cube = Payload {
            mass_kg: self.cube_mass_kg,
            frame: 5,
            point_mm: self.cube_in_tool_mm,
        };
        let payloads: &[Payload] = if holding { &[camera, cube] } else { &[camera] };
        shoulder_sag_deg(
            &self.chain,
            q,
            payloads,
            self.shoulder_compliance_deg_per_kg_m,
        )
    }
}

/// The arm as it truly is after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueArmState {
    /// True DH joint angles q1..q5 (bias, sag, backlash, deadband and noise applied), deg.
    pub joints_deg: ArmJointsDeg,
    /// True gripper angle, deg.
    pub gripper_deg: f64,
    /// Gap between the jaws, mm (a held cube keeps them apart).
    pub jaw_gap_mm: f64,
    /// The gripper servo is commanded closed on a cube and cannot reach its target.
    pub gripper_stalled: bool,
    /// Shoulder sag included in `joints_deg[1]`, deg.
    pub shoulder_sag_deg: f64,
}

impl TrueArmState {
    /// The true tool pose (frame 5).
    pub fn tool_pose(&self, chain: &DhChain) -> Isometry3<f64> {
        chain.frames(&self.joints_deg)[4]
    }
}

/// The arm's servos and joints over time. Pure: the same inputs and seed give the same states.
#[derive(Debug, Clone)]
pub struct ArmPhysics {
    pub model: ArmModel,
    /// Where each servo is heading after its deadband (channel order), deg.
    latched_deg: [f64; 6],
    /// Each servo's own position (channel order), deg.
    servo_deg: [f64; 6],
    /// Each output shaft after the gear play (channel order), deg.
    output_deg: [f64; 6],
    rng: SimRng,
}

impl ArmPhysics {
    /// Servos resting at `servo_deg` (channel order), e.g. the firmware's boot angles.
    pub fn new(model: ArmModel, servo_deg: [f64; 6], seed: u64) -> ArmPhysics {
        ArmPhysics {
            model,
            latched_deg: servo_deg,
            servo_deg,
            output_deg: servo_deg,
            rng: SimRng::stream(seed, NOISE_STREAM),
        }
    }

    /// Advances `dt_ms` with the servos commanded to `servo_deg` (channel order, what the
    /// firmware drives); `holding` says a cube is between the jaws (it loads the shoulder and
    /// blocks the jaws).
    pub fn step(&mut self, servo_deg: [f64; 6], dt_ms: f64, holding: bool) -> TrueArmState {
        let max_move = self.model.servo_speed_deg_per_s * dt_ms.max(0.0) / 1000.0;
        let half_play = self.model.backlash_deg / 2.0;
        let lanes = servo_deg
            .iter()
            .zip(&mut self.latched_deg)
            .zip(&mut self.servo_deg)
            .zip(&mut self.output_deg);
        for (((&command, latched), servo), output) in lanes {
            if (command - *latched).abs() > self.model.deadband_deg {
                *latched = command;
            }
            let to_go = *latched - *servo;
            *servo += to_go.clamp(-max_move, max_move);
            let lag = *servo - *output;
            if lag > half_play {
                *output = *servo - half_play;
            } else if lag < -half_play {
                *output = *servo + half_play;
            }
        }
        self.state(servo_deg, holding)
    }

    /// Steps until every servo has reached its command (a long settle).
    pub fn settle(&mut self, servo_deg: [f64; 6], holding: bool) -> TrueArmState {
        let span = servo_deg
            .iter()
            .zip(&self.servo_deg)
            .map(|(to, at)| (to - at).abs())
            .fold(0.0, f64::max);
        let ms = 1000.0 * span / self.model.servo_speed_deg_per_s + 1.0;
        self.step(servo_deg, ms, holding)
    }

    fn state(&mut self, commanded: [f64; 6], holding: bool) -> TrueArmState {
        let m = &self.model;
        let [c0, c1, c2, c3, c4, gripper_channel] = m.channel;
        let [d0, d1, d2, d3, d4, gripper_direction] = m.direction;
        let mut q = [0.0; 5];
        let lanes = q
            .iter_mut()
            .zip([c0, c1, c2, c3, c4])
            .zip([d0, d1, d2, d3, d4])
            .zip(m.bias_deg)
            .zip(m.gain);
        for ((((qi, channel), direction), bias), gain) in lanes {
            *qi = direction * gain * (channel.of(&self.output_deg) - bias);
        }
        let sag = m.shoulder_sag_deg(&q, holding);
        let [_, shoulder, ..] = &mut q;
        *shoulder += sag;
        if m.joint_noise_deg > 0.0 {
            for qi in &mut q {
                *qi += m.joint_noise_deg * self.rng.normal();
            }
        }
        let gripper_deg = gripper_direction * gripper_channel.of(&self.output_deg);
        let commanded_deg = gripper_direction * gripper_channel.of(&commanded);
        let free_gap = m.gripper.free_gap_mm(gripper_deg);
        let cube = m.gripper.cube_size_mm;
        let (jaw_gap_mm, gripper_stalled) = if holding {
            (
                free_gap.max(cube),
                m.gripper.free_gap_mm(commanded_deg) < cube,
            )
        } else {
            (free_gap, false)
        };
        TrueArmState {
            joints_deg: q,
            gripper_deg,
            jaw_gap_mm,
            gripper_stalled,
            shoulder_sag_deg: sag,
        }
    }
}

/// The servo angles (channel order) the console sends for DH joints `q` and a gripper angle:
/// the servo bus's mapping (direction * joint + offset_deg), rounded to the firmware's integers
/// and clamped to its -90..90 range.
pub fn servo_command_deg(config: &Config, q: &ArmJointsDeg, gripper_deg: f64) -> [f64; 6] {
    let map = ServoMap::from_config(config);
    let limit = f64::from(crate::firmware_limit::FIRMWARE_LIMIT_DEG);
    let mut servo = [0.0; CHANNELS];
    let angles = Joint::ARM
        .into_iter()
        .zip(*q)
        .chain(std::iter::once((Joint::Gripper, gripper_deg)));
    for (joint, angle) in angles {
        *map.channel(joint).slot(&mut servo) = map
            .servo_from_joint(joint, angle)
            .round()
            .clamp(-limit, limit);
    }
    servo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_scales_the_true_joint_after_the_bias() {
        let mut config = crate::config::shipped();
        let sim = config.sim.as_mut().unwrap();
        sim.arm.joint_noise_deg = 0.0;
        sim.arm.backlash_deg = 0.0;
        sim.arm.shoulder_compliance_deg_per_kg_m = 0.0;
        sim.arm.gain.elbow = 1.05;
        sim.arm.bias_deg.elbow = 2.0;
        let sim = sim.clone();
        let servo = [0.0, 0.0, 42.0, 0.0, 0.0, 0.0];
        let mut arm = ArmPhysics::new(ArmModel::from_config(&config, &sim), servo, 1);
        let q = arm.settle(servo, false).joints_deg;
        assert!((q[2] - 1.05 * 40.0).abs() < 1e-9, "{q:?}");
    }
}
