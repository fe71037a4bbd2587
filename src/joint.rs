//! The arm's six servo channels by name, and the DH joint vector of the five arm joints.

use crate::config::{JointConfig, Joints};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The five DH joint angles q1..q5 in degrees.
pub type ArmJointsDeg = [f64; 5];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Joint {
    Base,
    Shoulder,
    Elbow,
    WristPitch,
    WristRoll,
    Gripper,
}

impl Joint {
    /// All six, in DH order with the gripper last.
    pub const ALL: [Joint; 6] = [
        Joint::Base,
        Joint::Shoulder,
        Joint::Elbow,
        Joint::WristPitch,
        Joint::WristRoll,
        Joint::Gripper,
    ];
    /// The five that the kinematics knows, q1..q5.
    pub const ARM: [Joint; 5] = [
        Joint::Base,
        Joint::Shoulder,
        Joint::Elbow,
        Joint::WristPitch,
        Joint::WristRoll,
    ];

    /// The config key of this joint (`wrist_pitch`).
    pub fn key(self) -> &'static str {
        match self {
            Joint::Base => "base",
            Joint::Shoulder => "shoulder",
            Joint::Elbow => "elbow",
            Joint::WristPitch => "wrist_pitch",
            Joint::WristRoll => "wrist_roll",
            Joint::Gripper => "gripper",
        }
    }

    pub fn from_key(key: &str) -> Option<Joint> {
        Joint::ALL.into_iter().find(|j| j.key() == key)
    }

    /// Index into [`Joint::ALL`] (and into an [`ArmJointsDeg`] for the arm joints).
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Joint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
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

/// Parses `"q1,q2,q3,q4[,q5]"` degrees; a missing q5 takes `default_q5`.
pub fn parse_joint_list(text: &str, default_q5: f64) -> Result<ArmJointsDeg, String> {
    let values = parse_numbers(text)?;
    match values.len() {
        4 => Ok([values[0], values[1], values[2], values[3], default_q5]),
        5 => Ok([values[0], values[1], values[2], values[3], values[4]]),
        n => Err(format!(
            "expected 4 or 5 joint angles in degrees (q1,q2,q3,q4[,q5]), got {n}"
        )),
    }
}

/// Parses a comma-separated list of finite numbers.
pub fn parse_numbers(text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|part| {
            let part = part.trim();
            match part.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(format!("'{part}' is not a finite number")),
            }
        })
        .collect()
}
