//! `--sim-bias base=6,shoulder=-2`: per-joint assembly bias overrides, by joint name, deg.

use crate::config::JointBiasDeg;
use crate::joint::Joint;

/// Parses `name=deg` pairs separated by commas onto `base` (joints not named keep theirs).
pub fn parse_bias(text: &str, base: JointBiasDeg) -> Result<JointBiasDeg, String> {
    let mut bias = base;
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part
            .split_once('=')
            .ok_or_else(|| format!("'{part}' is not joint=degrees (e.g. base=6,shoulder=-2)"))?;
        let joint = Joint::from_key(name.trim()).filter(|j| *j != Joint::Gripper).ok_or_else(|| {
            format!("'{}' is not an arm joint: use base, shoulder, elbow, wrist_pitch or wrist_roll", name.trim())
        })?;
        let deg: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| format!("'{}' is not a finite number of degrees", value.trim()))?;
        *bias_mut(&mut bias, joint) = deg;
    }
    Ok(bias)
}

fn bias_mut(bias: &mut JointBiasDeg, joint: Joint) -> &mut f64 {
    match joint {
        Joint::Base => &mut bias.base,
        Joint::Shoulder => &mut bias.shoulder,
        Joint::Elbow => &mut bias.elbow,
        Joint::WristPitch => &mut bias.wrist_pitch,
        Joint::WristRoll | Joint::Gripper => &mut bias.wrist_roll,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_named_joints_only() {
        let base = JointBiasDeg {
            elbow: 1.5,
            ..JointBiasDeg::default()
        };
        let b = parse_bias("base=6, shoulder=-2", base).unwrap();
        assert_eq!(
            (b.base, b.shoulder, b.elbow, b.wrist_roll),
            (6.0, -2.0, 1.5, 0.0)
        );
    }

    #[test]
    fn refuses_unknown_joints_and_bad_numbers() {
        assert!(
            parse_bias("gripper=3", JointBiasDeg::default())
                .unwrap_err()
                .contains("not an arm joint")
        );
        assert!(parse_bias("knee=3", JointBiasDeg::default()).is_err());
        assert!(
            parse_bias("base=x", JointBiasDeg::default())
                .unwrap_err()
                .contains("finite")
        );
        assert!(
            parse_bias("base", JointBiasDeg::default())
                .unwrap_err()
                .contains("joint=degrees")
        );
    }
}
