//! `[sort.servo]`: the visual servo at the approach point (`[sort] visual_servo = true`). The
//! wrist camera sees the cube below the open jaws; its offset from where it appears when the
//! jaws are exactly over it is the correction of the target, until it is within `tolerance_mm`
//! or `max_iterations` looks were taken.

use super::check::Checker;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VisualServo {
    /// The jaws descend once the measured offset is within this, mm.
    pub tolerance_mm: f64,
    /// Looks at the approach point per grasp; after the last one the jaws descend on the last
    /// correction (the grasp check judges the result), count.
    pub max_iterations: u32,
    /// The cube's blob must lie within this of where it is expected, px.
    pub search_radius_px: f64,
    /// ... and cover at least this share of the expected cube's outline, ratio.
    pub min_area_ratio: f64,
}

impl Default for VisualServo {
    /// The shipped config's values (a config written before the visual servo gets them).
    fn default() -> Self {
        VisualServo {
            tolerance_mm: 2.0,
            max_iterations: 3,
            search_radius_px: 120.0,
            min_area_ratio: 0.3,
        }
    }
}

pub(super) fn validate(c: &mut Checker, s: &VisualServo) {
    let p = |key: &str| format!("sort.servo.{key}");
    c.within(&p("tolerance_mm"), s.tolerance_mm, 0.1, 20.0, "mm");
    if !(1..=10).contains(&s.max_iterations) {
        c.fail(
            p("max_iterations"),
            format!("{} is outside 1..10", s.max_iterations),
        );
    }
    c.within(
        &p("search_radius_px"),
        s.search_radius_px,
        1.0,
        2000.0,
        "px",
    );
    c.within(
        &p("min_area_ratio"),
        s.min_area_ratio,
        0.01,
        1.0,
        "(share of the expected outline)",
    );
}
