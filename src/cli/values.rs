//! Command-line values as types, parsed by clap (`value_parser`, `value_enum`): a malformed
//! value is refused with its flag named and exit code 2 before any command runs. Clap stays
//! here: the core types it lists ([`Fault`], [`MotionStyle`]) are described to it below.

use crate::config::Config;
use crate::exit::CommandError;
use crate::joint::{ArmJointsDeg, Joint, ListError, parse_numbers};
use crate::number_text::number;
use crate::sim::firmware::Fault;
use crate::sort::MotionStyle;
use clap::builder::PossibleValue;
use std::str::FromStr;

pub use crate::joint::JointList;
pub use crate::sim::bias::BiasOverrides;
pub use crate::time_scale::TimeScale;

/// A point `x,y,z` in millimetres, robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMm(pub [f64; 3]);

impl FromStr for PointMm {
    type Err = ListError;

    fn from_str(text: &str) -> Result<PointMm, ListError> {
        match parse_numbers(text)?.as_slice() {
            &[x, y, z] => Ok(PointMm([x, y, z])),
            other => Err(ListError::Count {
                expected: "a point as x,y,z in millimetres",
                got: other.len(),
            }),
        }
    }
}

/// A finite number (clap's own f64 parser takes `nan` and `inf`).
pub fn finite(text: &str) -> Result<f64, String> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("'{text}' is not a finite number"))
}

/// A light level within the range `sim.render.light_level` allows.
pub fn light_level(text: &str) -> Result<f64, String> {
    let (lo, hi) = crate::config::SIM_LIGHT_LEVEL_RANGE;
    let v = finite(text)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{} is outside the allowed range {lo}..{hi} (1.0 nominal)",
            number(v)
        ))
    }
}

/// A number of cubes within the range `sim.cube_count` allows.
pub fn cube_count(text: &str) -> Result<u32, String> {
    let max = crate::config::SIM_MAX_CUBES;
    text.trim()
        .parse::<u32>()
        .ok()
        .filter(|n| *n <= max)
        .ok_or_else(|| format!("'{text}' is outside the allowed range 0..{max} cubes"))
}

/// `--faults` and `--sim-faults`: each fault by its name, with what it does.
impl clap::ValueEnum for Fault {
    fn value_variants<'a>() -> &'a [Self] {
        &Fault::ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let help = match self {
            Fault::Silent => {
                "Stops answering after boot: input is ignored, nothing but boot banners is printed"
            }
            Fault::ResetDuringSet => {
                "The next SET browns the Uno out with its first step (a stalled servo's current): \
                 motion stops, the sketch restarts (channels to 0) and prints its `READY` banner"
            }
            Fault::DropReady => "The next SET moves but never reports `READY`",
            Fault::Garble => "Every reply line has a byte corrupted",
            Fault::Stall => "Motion ten times slower than the timing model",
        };
        Some(PossibleValue::new(self.name()).help(help))
    }
}

/// `--motion planned|original`.
impl clap::ValueEnum for MotionStyle {
    fn value_variants<'a>() -> &'a [Self] {
        &[MotionStyle::Planned, MotionStyle::Original]
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(match self {
            MotionStyle::Planned => "planned",
            MotionStyle::Original => "original",
        }))
    }
}

/// Joint angles given with `flag` (`--joints`) must lie within the soft limits of
/// `[joints.*]`: the arm cannot have stood anywhere else.
pub fn within_soft_limits(
    config: &Config,
    flag: &str,
    q: &ArmJointsDeg,
) -> Result<(), CommandError> {
    for (i, (joint, deg)) in Joint::ARM.iter().zip(q).enumerate() {
        let limits = config.joints.get(*joint);
        if !(limits.min_deg..=limits.max_deg).contains(deg) {
            return Err(CommandError::bad_input(format!(
                "{flag}: q{} = {} deg is outside the soft limits {}..{} deg of joints.{joint} in the config",
                i + 1,
                number(*deg),
                number(limits.min_deg),
                number(limits.max_deg)
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_need_three_finite_numbers() {
        assert_eq!("1, 2,-3".parse(), Ok(PointMm([1.0, 2.0, -3.0])));
        assert!(matches!(
            "1,2".parse::<PointMm>(),
            Err(ListError::Count { got: 2, .. })
        ));
        assert!(matches!(
            "1,nan,3".parse::<PointMm>(),
            Err(ListError::NotANumber { .. })
        ));
    }

    #[test]
    fn the_light_level_keeps_to_the_config_range() {
        assert_eq!(light_level("1.5"), Ok(1.5));
        assert!(light_level("0").is_err());
        assert!(light_level("inf").is_err());
    }
}
