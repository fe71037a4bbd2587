//! `[pick]`: what the sort engine needs to know about the cubes and the gripper to plan a pick,
//! and how long it lets the arm settle before it looks.

use super::check::{Checker, Problem};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Pick {
    /// Centre of the jaw pads beyond the tool point along the approach, mm.
    pub pad_depth_mm: f64,
    /// How far back along the approach the tool waits before the straight descent, mm.
    pub approach_mm: f64,
    /// A sighting this close to a known cube of the same colour is that cube, mm.
    pub match_radius_mm: f64,
    /// A cube of another colour caught instead of the one aimed at is the nearest known cube
    /// of its colour within this of the aim (the jaws closed beside the target), mm.
    pub caught_radius_mm: f64,
    /// Pause at the survey pose before a frame is taken, ms (the arm stops swinging).
    pub settle_ms: u64,
    /// Step of the wrist-roll search that turns the jaws to the cube's faces, deg.
    pub roll_step_deg: f64,
    /// The rig's shoulder sag per gravity torque of its payload, as calibrated, deg/(kg*m);
    /// 0 aims without sag compensation.
    pub shoulder_compliance_deg_per_kg_m: f64,
    /// The wrist camera and its mount, g.
    pub camera_mass_g: f64,
    /// One cube, g.
    pub cube_mass_g: f64,
    /// A bin is wider than its point: when the servos cannot reach the point (an offset
    /// near a servo's end), the cube may be dropped up to this far from it, mm.
    pub bin_drop_radius_mm: f64,
}

/// Problems of the `[pick]` section.
pub(super) fn validate(p: &Pick) -> Vec<Problem> {
    let mut c = Checker::default();
    c.within("pick.pad_depth_mm", p.pad_depth_mm, 0.0, 150.0, "mm");
    c.within("pick.approach_mm", p.approach_mm, 10.0, 200.0, "mm");
    c.within("pick.match_radius_mm", p.match_radius_mm, 1.0, 100.0, "mm");
    c.within(
        "pick.caught_radius_mm",
        p.caught_radius_mm,
        1.0,
        200.0,
        "mm",
    );
    c.within("pick.roll_step_deg", p.roll_step_deg, 0.05, 10.0, "deg");
    c.within(
        "pick.shoulder_compliance_deg_per_kg_m",
        p.shoulder_compliance_deg_per_kg_m,
        0.0,
        1000.0,
        "deg/(kg*m)",
    );
    c.within("pick.camera_mass_g", p.camera_mass_g, 0.0, 2000.0, "g");
    c.within("pick.cube_mass_g", p.cube_mass_g, 0.0, 1000.0, "g");
    c.within(
        "pick.bin_drop_radius_mm",
        p.bin_drop_radius_mm,
        0.0,
        200.0,
        "mm",
    );
    if p.settle_ms > 10_000 {
        c.fail(
            "pick.settle_ms",
            format!("{} is outside the allowed range 0..10000 ms", p.settle_ms),
        );
    }
    c.into_problems()
}
