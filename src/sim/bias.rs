//! `--sim-bias base=6,shoulder=-2`: per-joint assembly bias overrides, by joint name, deg.

use crate::config::{JointBiasDeg, SIM_BIAS_LIMIT_DEG};
use crate::joint::Joint;

/// Why a `--sim-bias` list is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BiasError {
    #[error("'{part}' is not joint=degrees (e.g. base=6,shoulder=-2)")]
    NotAPair { part: String },
    #[error("'{name}' is not an arm joint: use base, shoulder, elbow, wrist_pitch or wrist_roll")]
    NotAnArmJoint { name: String },
    #[error("'{text}' is not a finite number of degrees")]
    NotANumber { text: String },
    #[error(
        "{joint}={} is outside the allowed range -{limit}..{limit} deg",
        crate::number_text::number(*.deg)
    )]
    OutOfRange { joint: Joint, deg: f64, limit: f64 },
}

/// `name=deg` pairs separated by commas, each within the range `sim.arm.bias_deg` allows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BiasOverrides(pub Vec<(Joint, f64)>);

impl BiasOverrides {
    /// `base` with the named joints replaced (joints not named keep theirs).
    pub fn apply(&self, base: JointBiasDeg) -> JointBiasDeg {
        let mut bias = base;
        for &(joint, deg) in &self.0 {
            if let Some(slot) = bias_mut(&mut bias, joint) {
                *slot = deg;
            }
        }
        bias
    }
}

impl std::str::FromStr for BiasOverrides {
    type Err = BiasError;

    fn from_str(text: &str) -> Result<BiasOverrides, BiasError> {
        let limit = SIM_BIAS_LIMIT_DEG;
        text.split(',')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(|part| {
                let (name, value) = part.split_once('=').ok_or_else(|| BiasError::NotAPair {
                    part: part.to_string(),
                })?;
                let joint = Joint::from_key(name.trim())
                    .filter(|j| *j != Joint::Gripper)
                    .ok_or_else(|| BiasError::NotAnArmJoint {
                        name: name.trim().to_string(),
                    })?;
                let deg: f64 = value
                    .trim()
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| BiasError::NotANumber {
                        text: value.trim().to_string(),
                    })?;
                if deg.abs() > limit {
                    return Err(BiasError::OutOfRange { joint, deg, limit });
                }
                Ok((joint, deg))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(BiasOverrides)
    }
}

/// The gripper has no assembly bias.
fn bias_mut(bias: &mut JointBiasDeg, joint: Joint) -> Option<&mut f64> {
    match joint {
        Joint::Base => Some(&mut bias.base),
        Joint::Shoulder => Some(&mut bias.shoulder),
        Joint::Elbow => Some(&mut bias.elbow),
        Joint::WristPitch => Some(&mut bias.wrist_pitch),
        Joint::WristRoll => Some(&mut bias.wrist_roll),
        Joint::Gripper => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<BiasOverrides, BiasError> {
        text.parse()
    }

    #[test]
    fn overrides_named_joints_only() {
        let base = JointBiasDeg {
            elbow: 1.5,
            ..JointBiasDeg::default()
        };
        let b = parse("base=6, shoulder=-2").unwrap().apply(base);
        assert_eq!(
            (b.base, b.shoulder, b.elbow, b.wrist_roll),
            (6.0, -2.0, 1.5, 0.0)
        );
    }

    #[test]
    fn refuses_unknown_joints_bad_numbers_and_big_biases() {
        assert!(matches!(
            parse("gripper=3"),
            Err(BiasError::NotAnArmJoint { .. })
        ));
        assert!(matches!(
            parse("knee=3"),
            Err(BiasError::NotAnArmJoint { .. })
        ));
        assert!(matches!(parse("base=x"), Err(BiasError::NotANumber { .. })));
        assert!(matches!(
            parse("base=inf"),
            Err(BiasError::NotANumber { .. })
        ));
        assert!(matches!(parse("base"), Err(BiasError::NotAPair { .. })));
        assert!(matches!(
            parse("elbow=-16"),
            Err(BiasError::OutOfRange {
                joint: Joint::Elbow,
                ..
            })
        ));
    }
}
