//! How fast a simulated clock runs against the wall clock, checked once where it is parsed
//! (`--time-scale` of the console, `visarm sim device` and `visarm arm`, and the console's
//! `console.time_scales`), and bounded to what the simulator can honour.

use crate::number_text::number;
use std::fmt;
use std::str::FromStr;

/// The fastest live scale, wall s per simulated s (a hundred times faster than real time).
/// The live simulator's clock thread brings the physics up to the clock every 10 ms of wall
/// time, at most 200 ticks of `sim.physics_tick_ms` (10 ms) at once before it coarsens its
/// steps: 0.005 is where that runs out, 0.01 leaves half of it for a loaded machine. Faster
/// still the physics skips, and at 1e-300 the clock's milliseconds overflow and a core spins.
pub const FASTEST: f64 = 0.01;
/// The slowest, wall s per simulated s (ten times slow motion). The firmware cannot be
/// interrupted mid-`SET`, and connecting waits out the Uno's boot: at 10 a stop already takes
/// up to 25 s (`safety.max_segment_ms` = 2.5 s) and connecting about 30 s; slower, the console
/// would sit for minutes where nothing can be cut short.
pub const SLOWEST: f64 = 10.0;

/// Wall seconds per device second: 1 is real time, 0.1 ten times faster. 0 means instant: the
/// device clock does not follow the wall clock at all but jumps straight to its next event
/// (every move finishes as soon as it is sent), so nothing ever waits.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct TimeScale(f64);

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "'{text}' is not a time scale: give 0 (instant) or a finite number from {FASTEST} to \
     {SLOWEST} wall s per simulated s (1 = real time, 0.1 = ten times faster)"
)]
pub struct TimeScaleError {
    pub text: String,
}

/// A live clock (the console's simulator) has no instant mode.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "'{text}' is not a live time scale: give a finite number from {FASTEST} to {SLOWEST} wall s \
     per simulated s (1 = real time, 0.1 = ten times faster)"
)]
pub struct LiveScaleError {
    pub text: String,
}

/// Whether `factor` is a live scale the simulator can honour.
pub fn is_live(factor: f64) -> bool {
    factor.is_finite() && (FASTEST..=SLOWEST).contains(&factor)
}

/// The message for a live scale out of range (`console.time_scales`).
pub fn live_range_text(factor: f64) -> String {
    format!(
        "{} is outside the allowed range {FASTEST}..{SLOWEST} wall s per simulated s (what the \
         simulator can honour)",
        number(factor)
    )
}

impl TimeScale {
    pub const REAL_TIME: TimeScale = TimeScale(1.0);
    pub const INSTANT: TimeScale = TimeScale(0.0);

    /// `None` unless `factor` is 0 or a live scale ([`FASTEST`]..=[`SLOWEST`]).
    pub fn new(factor: f64) -> Option<TimeScale> {
        (factor == 0.0 || is_live(factor)).then_some(TimeScale(factor))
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

/// `--time-scale` of the console: a live scale.
pub fn parse_live(text: &str) -> Result<f64, LiveScaleError> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|f| is_live(*f))
        .ok_or_else(|| LiveScaleError {
            text: text.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_instant_or_honourable_factors_parse() {
        assert_eq!("0.1".parse(), Ok(TimeScale(0.1)));
        assert_eq!("10".parse(), Ok(TimeScale(10.0)));
        assert_eq!("0.01".parse(), Ok(TimeScale(0.01)));
        assert!("0".parse::<TimeScale>().is_ok_and(TimeScale::is_instant));
        for bad in [
            "-1", "nan", "inf", "fast", "", "1e-300", "0.009", "10.5", "1e308",
        ] {
            assert!(bad.parse::<TimeScale>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_live_scale_has_no_instant() {
        assert_eq!(parse_live("0.5"), Ok(0.5));
        for bad in ["0", "1e-300", "100", "nan"] {
            assert!(parse_live(bad).is_err(), "{bad}");
        }
    }
}
