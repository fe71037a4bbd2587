//! How fast a simulated device's clock runs against the wall clock, checked once where it is
//! parsed (`--time-scale` of `visarm sim device` and `visarm arm`).

use std::fmt;
use std::str::FromStr;

/// Wall seconds per device second: 1 is real time, 0.1 ten times faster. 0 means instant: the
/// device clock does not follow the wall clock at all but jumps straight to its next event
/// (every move finishes as soon as it is sent), so nothing ever waits.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct TimeScale(f64);

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "'{text}' is not a time scale: give a finite number >= 0 (1 = real time, 0.1 = ten times \
     faster, 0 = instant)"
)]
pub struct TimeScaleError {
    pub text: String,
}

impl TimeScale {
    pub const REAL_TIME: TimeScale = TimeScale(1.0);
    pub const INSTANT: TimeScale = TimeScale(0.0);

    /// `None` unless `factor` is finite and >= 0.
    pub fn new(factor: f64) -> Option<TimeScale> {
        (factor.is_finite() && factor >= 0.0).then_some(TimeScale(factor))
    }

    pub fn factor(self) -> f64 {
        self.0
    }

    pub fn is_instant(self) -> bool {
        self.0 == 0.0
    }
}

impl Default for TimeScale {
    fn default() -> Self {
        TimeScale::REAL_TIME
    }
}

impl fmt::Display for TimeScale {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl FromStr for TimeScale {
    type Err = TimeScaleError;

    fn from_str(text: &str) -> Result<TimeScale, TimeScaleError> {
        text.trim()
            .parse::<f64>()
            .ok()
            .and_then(TimeScale::new)
            .ok_or_else(|| TimeScaleError {
                text: text.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_finite_non_negative_factors_parse() {
        assert_eq!("0.1".parse(), Ok(TimeScale(0.1)));
        assert!("0".parse::<TimeScale>().is_ok_and(TimeScale::is_instant));
        for bad in ["-1", "nan", "inf", "fast", ""] {
            assert!(bad.parse::<TimeScale>().is_err(), "{bad}");
        }
    }
}
