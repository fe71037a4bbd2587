//! The arm's six servo channels by name, and the DH joint vector of the five arm joints.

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

/// A comma-separated list of numbers that is not what it should be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ListError {
    #[error("'{text}' is not a finite number")]
    NotANumber { text: String },
    #[error("expected {expected}, got {got} numbers")]
    Count { expected: &'static str, got: usize },
}

/// Parses a comma-separated list of finite numbers.
pub fn parse_numbers(text: &str) -> Result<Vec<f64>, ListError> {
    text.split(',')
        .map(|part| {
            let part = part.trim();
            part.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| ListError::NotANumber {
                    text: part.to_string(),
                })
        })
        .collect()
}

/// `q1,q2,q3,q4[,q5]` in degrees as typed: q5 may be left out and then comes from the config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointList {
    pub q1_to_q4: [f64; 4],
    pub q5: Option<f64>,
}

impl JointList {
    /// The five angles, with `default_q5` where q5 was not given.
    pub fn resolve(&self, default_q5: f64) -> ArmJointsDeg {
        let [a, b, c, d] = self.q1_to_q4;
        [a, b, c, d, self.q5.unwrap_or(default_q5)]
    }
}

impl std::str::FromStr for JointList {
    type Err = ListError;

    fn from_str(text: &str) -> Result<JointList, ListError> {
        match parse_numbers(text)?.as_slice() {
            &[a, b, c, d] => Ok(JointList {
                q1_to_q4: [a, b, c, d],
                q5: None,
            }),
            &[a, b, c, d, e] => Ok(JointList {
                q1_to_q4: [a, b, c, d],
                q5: Some(e),
            }),
            other => Err(ListError::Count {
                expected: "4 or 5 joint angles in degrees (q1,q2,q3,q4[,q5])",
                got: other.len(),
            }),
        }
    }
}
