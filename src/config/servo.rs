//! `[sort.servo]`: the visual servo at the approach point (`[sort] visual_servo = true`). The
//! wrist camera sees the cube below the open jaws; its offset from where it appears when the
//! jaws are exactly over it is the correction of the target, until it is within `tolerance_mm`
//! or `max_iterations` looks were taken. The cube's apparent size against its known edge gives
//! its depth (the height error along the approach); the open jaws' finger tips, in view below
//! it, show where the camera truly sits on the jaws (a bent bracket).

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
    /// The jaws descend once the measured height error is within this too, mm.
    #[serde(default = "default_height_tolerance_mm")]
    pub height_tolerance_mm: f64,
    /// Gap between the open jaws' fingers, mm (where their tips appear in the look).
    #[serde(default = "default_jaw_gap_mm")]
    pub jaw_gap_mm: f64,
    /// The finger tips may appear this far from where the camera mount puts them, px; 0: the
    /// look does not search for them (the mount is taken as it is).
    #[serde(default = "default_jaw_search_px")]
    pub jaw_search_px: f64,
    /// A pixel of a finger is at most this bright (HSV value, 0..255), grey level.
    #[serde(default = "default_jaw_max_value")]
    pub jaw_max_value: f64,
    /// Learn the joints' errors from the run's looks and plan with them (the drop into the
    /// bins and the next approach); off: every plan is the model's.
    #[serde(default = "default_learn_joints")]
    pub learn_joints: bool,
    /// A look's error across the view, as the fit weighs it, mm (one sigma) ...
    #[serde(default = "default_learn_sigma_mm")]
    pub learn_sigma_mm: f64,
    /// ... and in height, this many times larger (the height comes from the cube's size), ratio.
    #[serde(default = "default_learn_height_ratio")]
    pub learn_height_ratio: f64,
    /// The joint errors expected before any look, deg (one sigma): the fit's damping.
    #[serde(default = "default_learn_prior_deg")]
    pub learn_prior_deg: f64,
    /// More looks than this weigh as much as this many (their errors are largely shared),
    /// count.
    #[serde(default = "default_learn_max_looks")]
    pub learn_max_looks: f64,
}

fn default_learn_max_looks() -> f64 {
    6.0
}

fn default_learn_joints() -> bool {
    true
}

fn default_learn_sigma_mm() -> f64 {
    3.0
}

fn default_learn_height_ratio() -> f64 {
    3.0
}

fn default_learn_prior_deg() -> f64 {
    5.0
}

fn default_height_tolerance_mm() -> f64 {
    4.0
}

fn default_jaw_gap_mm() -> f64 {
    50.0
}

fn default_jaw_search_px() -> f64 {
    160.0
}

fn default_jaw_max_value() -> f64 {
    90.0
}

impl Default for VisualServo {
    /// The shipped config's values (a config written before the visual servo gets them).
    fn default() -> Self {
        VisualServo {
            tolerance_mm: 2.0,
            max_iterations: 3,
            search_radius_px: 300.0,
            min_area_ratio: 0.3,
            height_tolerance_mm: default_height_tolerance_mm(),
            jaw_gap_mm: default_jaw_gap_mm(),
            jaw_search_px: default_jaw_search_px(),
            jaw_max_value: default_jaw_max_value(),
            learn_joints: default_learn_joints(),
            learn_sigma_mm: default_learn_sigma_mm(),
            learn_height_ratio: default_learn_height_ratio(),
            learn_prior_deg: default_learn_prior_deg(),
            learn_max_looks: default_learn_max_looks(),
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
    c.within(
        &p("height_tolerance_mm"),
        s.height_tolerance_mm,
        0.1,
        30.0,
        "mm",
    );
    c.within(&p("jaw_gap_mm"), s.jaw_gap_mm, 5.0, 150.0, "mm");
    c.within(&p("jaw_search_px"), s.jaw_search_px, 0.0, 400.0, "px");
    c.within(
        &p("jaw_max_value"),
        s.jaw_max_value,
        1.0,
        254.0,
        "(grey level)",
    );
    c.within(&p("learn_sigma_mm"), s.learn_sigma_mm, 0.1, 50.0, "mm");
    c.within(
        &p("learn_height_ratio"),
        s.learn_height_ratio,
        1.0,
        100.0,
        "(times the look's error across)",
    );
    c.within(&p("learn_prior_deg"), s.learn_prior_deg, 0.1, 30.0, "deg");
    c.within(
        &p("learn_max_looks"),
        s.learn_max_looks,
        1.0,
        1000.0,
        "(looks)",
    );
}
