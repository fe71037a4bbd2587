//! Joint <-> servo mapping from the config: servo_deg = direction · joint_deg + offset_deg per
//! channel, the gripper on its own channel like any other joint. Only the gate rounds.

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
        let j = self.joint(joint);
        f64::from(j.direction) * joint_deg + j.offset_deg
    }

    /// The joint angle a servo angle stands for, deg.
    pub fn joint_from_servo(&self, joint: Joint, servo_deg: f64) -> f64 {
        let j = self.joint(joint);
        (servo_deg - j.offset_deg) * f64::from(j.direction)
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
}
