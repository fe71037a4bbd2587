//! Joint <-> servo mapping from the config: joint_deg = direction · gain · (servo_deg -
//! offset_deg) per channel, so servo_deg = direction · joint_deg / gain + offset_deg (the
//! simulator's true arm follows the same law with its own bias and gain); the gripper on its
//! own channel like any other joint. Only the gate rounds.

use super::codec::{CHANNELS, Channel};
use crate::config::{Config, JointConfig, Joints};
use crate::joint::{ArmJointsDeg, Joint};

/// The six joints' channels, offsets, directions and soft limits.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoMap {
    joints: Joints,
}

impl ServoMap {
    pub fn from_config(config: &Config) -> Self {
        ServoMap {
            joints: config.joints.clone(),
        }
    }

    pub fn joint(&self, joint: Joint) -> &JointConfig {
        self.joints.get(joint)
    }

    /// The servo channel a joint drives. Validation refuses channels beyond the last and
    /// duplicates; a config built by hand with a larger number drives the last channel.
    pub fn channel(&self, joint: Joint) -> Channel {
        let number = self.joint(joint).channel;
        Channel::new(number).unwrap_or(Channel::ALL[CHANNELS - 1])
    }

    /// The joint a channel drives, if any.
    pub fn joint_on(&self, channel: Channel) -> Option<Joint> {
        Joint::ALL.into_iter().find(|&j| self.channel(j) == channel)
    }

    /// The (unrounded) servo angle for a joint angle, deg.
    pub fn servo_from_joint(&self, joint: Joint, joint_deg: f64) -> f64 {
        self.joint(joint).servo_from_joint(joint_deg)
    }

    /// The servo angles of q1..q5 in whole degrees, as the firmware is sent them (the gate
    /// rounds alike), deg.
    pub fn whole_servo_deg(&self, q: &ArmJointsDeg) -> [f64; 5] {
        let mut out = [0.0; 5];
        for ((slot, j), v) in out.iter_mut().zip(Joint::ARM).zip(q) {
            *slot = self.servo_from_joint(j, *v).round();
        }
        out
    }

    /// The joint angle a servo angle stands for, deg.
    pub fn joint_from_servo(&self, joint: Joint, servo_deg: f64) -> f64 {
        self.joint(joint).joint_from_servo(servo_deg)
    }

    /// Joint angles q1..q5 and the gripper from per-channel servo angles.
    pub fn joints_from_servos(&self, servo_deg: &[f64; CHANNELS]) -> (ArmJointsDeg, f64) {
        let q =
            Joint::ARM.map(|joint| self.joint_from_servo(joint, self.channel(joint).of(servo_deg)));
        let gripper =
            self.joint_from_servo(Joint::Gripper, self.channel(Joint::Gripper).of(servo_deg));
        (q, gripper)
    }
}

impl JointConfig {
    /// The (unrounded) servo angle for a joint angle, deg: direction · joint / gain + offset.
    /// At gain 1 the division is exact, the angle the same as without a gain.
    pub fn servo_from_joint(&self, joint_deg: f64) -> f64 {
        f64::from(self.direction) * joint_deg / self.gain + self.offset_deg
    }

    /// The joint angle a servo angle stands for, deg: direction · gain · (servo - offset).
    pub fn joint_from_servo(&self, servo_deg: f64) -> f64 {
        (servo_deg - self.offset_deg) * f64::from(self.direction) * self.gain
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn config() -> Config {
        crate::config::shipped()
    }

    #[test]
    fn offset_direction_and_channel_round_trip() {
        let mut c = config();
        c.joints.elbow.offset_deg = 3.5;
        c.joints.elbow.direction = -1;
        c.joints.base.channel = 4;
        c.joints.wrist_roll.channel = 0;
        let m = ServoMap::from_config(&c);
        assert_eq!(m.servo_from_joint(Joint::Elbow, 20.0), -16.5);
        assert_eq!(m.joint_from_servo(Joint::Elbow, -16.5), 20.0);
        assert_eq!(m.channel(Joint::Base).index(), 4);
        let (q, g) = m.joints_from_servos(&[-10.0, 1.0, -16.5, 3.0, 7.0, 35.0]);
        assert_eq!(q, [7.0, 1.0, 20.0, 3.0, -10.0]);
        assert_eq!(g, 35.0);
    }

    #[test]
    fn a_gain_scales_the_joint_both_ways_as_the_simulator_s_arm_does() {
        let mut c = config();
        c.joints.elbow.offset_deg = 2.0;
        c.joints.elbow.direction = -1;
        c.joints.elbow.gain = 1.04;
        let m = ServoMap::from_config(&c);
        // The true arm: joint = direction * gain * (servo - bias); bias 2 here.
        let servo = m.servo_from_joint(Joint::Elbow, 52.0);
        assert!((-1.04 * (servo - 2.0) - 52.0).abs() < 1e-12, "{servo}");
        assert!((m.joint_from_servo(Joint::Elbow, servo) - 52.0).abs() < 1e-12);
        assert!((servo - (-50.0 + 2.0)).abs() < 1e-12, "{servo}");
    }

    proptest::proptest! {
        #[test]
        fn servo_and_joint_are_inverse(
            gain in 0.8f64..1.2,
            offset in -45.0f64..45.0,
            q in -90.0f64..90.0,
            minus in proptest::bool::ANY,
        ) {
            let mut j = config().joints.shoulder;
            j.gain = gain;
            j.offset_deg = offset;
            j.direction = if minus { -1 } else { 1 };
            proptest::prop_assert!((j.joint_from_servo(j.servo_from_joint(q)) - q).abs() < 1e-9);
        }

        #[test]
        fn gain_one_is_the_mapping_without_gains_to_the_bit(
            offset in -45.0f64..45.0,
            q in -90.0f64..90.0,
            minus in proptest::bool::ANY,
        ) {
            let mut j = config().joints.base;
            j.offset_deg = offset;
            j.direction = if minus { -1 } else { 1 };
            let d = f64::from(j.direction);
            proptest::prop_assert_eq!(j.servo_from_joint(q).to_bits(), (d * q + offset).to_bits());
            proptest::prop_assert_eq!(
                j.joint_from_servo(q).to_bits(),
                ((q - offset) * d).to_bits()
            );
        }
    }
}
