//! `[vision.grasp]`: the grasp check at the lift pose. It predicts the held cube in the image
//! from FK, the camera mount and the wrist roll, and these say how far the cube may sit off the
//! jaw centre, what of the fingers hides it, and how much of it must show the target's colour.

use super::check::Checker;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GraspCheck {
    /// A held cube's centre off the jaw centre along the jaw faces, still held, mm.
    pub along_tolerance_mm: f64,
    /// ... along the approach, mm.
    pub height_tolerance_mm: f64,
    /// The offsets are tried in steps of this, mm.
    pub offset_step_mm: f64,
    /// The fingers as the camera sees them (they hide part of a held cube), mm.
    pub finger_width_mm: f64,
    pub finger_thickness_mm: f64,
    pub finger_length_mm: f64,
    /// Fewer visible pixels of the expected cube than this and the check cannot judge, px.
    pub min_visible_px: f64,
    /// At least this share of the visible outline in one colour class: a cube of that colour
    /// is held, ratio.
    pub min_coverage: f64,
    /// The board's cubes (as the last survey placed them) are kept out of the count inside
    /// their outlines grown by this, px.
    pub board_margin_px: f64,
}

pub(super) fn validate(c: &mut Checker, g: &GraspCheck) {
    let p = |key: &str| format!("vision.grasp.{key}");
    c.within(
        &p("along_tolerance_mm"),
        g.along_tolerance_mm,
        0.0,
        50.0,
        "mm",
    );
    c.within(
        &p("height_tolerance_mm"),
        g.height_tolerance_mm,
        0.0,
        50.0,
        "mm",
    );
    c.within(&p("offset_step_mm"), g.offset_step_mm, 0.5, 50.0, "mm");
    c.within(&p("finger_width_mm"), g.finger_width_mm, 0.0, 100.0, "mm");
    c.within(
        &p("finger_thickness_mm"),
        g.finger_thickness_mm,
        0.0,
        50.0,
        "mm",
    );
    c.within(&p("finger_length_mm"), g.finger_length_mm, 0.0, 200.0, "mm");
    c.within(&p("min_visible_px"), g.min_visible_px, 1.0, 1e6, "px");
    c.within(
        &p("min_coverage"),
        g.min_coverage,
        0.05,
        1.0,
        "(share of the visible outline)",
    );
    c.within(&p("board_margin_px"), g.board_margin_px, 0.0, 200.0, "px");
}
