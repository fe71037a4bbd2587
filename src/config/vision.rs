//! `[vision]`: the thresholds of board registration, colour detection, the grasp check and
//! camera calibration, with their validation (kept apart from `schema.rs`/`validate.rs`).

use super::Config;
use super::check::{Checker, Problem};
use super::grasp::GraspCheck;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Vision {
    /// Edge of a cube, mm: its top face lies this far above the board.
    pub cube_size_mm: f64,
    /// CLAHE on the V channel: clip limit and tiles per side.
    pub clahe_clip_limit: f64,
    pub clahe_tiles: u32,
    /// Median filter and opening kernel of the colour masks, px (odd).
    pub median_px: u32,
    pub open_px: u32,
    /// Board mask: the squares plus this margin of paper, mm.
    pub board_margin_mm: f64,
    /// A blob's top face: pixels with at least this fraction of the blob's bright chroma
    /// (max - min of B, G, R; shading scales it, additive glare does not change it).
    pub top_face_chroma_ratio: f64,
    /// Bright chroma of a blob: this percentile of its pixels' chroma (robust to noise), 0..1.
    pub top_face_chroma_percentile: f64,
    /// Top face area on its plane over the cube's face area: accepted range.
    pub top_area_ratio: [f64; 2],
    /// A top face within this fraction of the cube's face area is taken at once.
    pub top_area_good_tolerance: f64,
    /// Longest over shortest side of the top face's rectangle on its plane, at most.
    pub top_aspect_max: f64,
    /// Top face area over its rectangle's area, at least.
    pub top_fill_min: f64,
    /// Pixels of a class's hue with at least this saturation may join a top face (glare
    /// washes colour out but keeps the hue), 0..255.
    pub glare_min_saturation: u8,
    /// Blobs smaller than this fraction of a cube's expected top-face footprint are noise.
    pub blob_min_footprint_ratio: f64,
    /// `--whole-image` (no board pose): blob area window, px.
    pub whole_image_area_px: [f64; 2],
    /// How a cube's position is measured: its top face's centre carried onto the cube-top
    /// plane (parallax-correct), or the paper's equation 16 on the whole blob's centroid (kept
    /// for comparison). Absent (configs written before this key): the top face.
    #[serde(default)]
    pub position_method: PositionMethod,
    /// `eq16`: the paper's max_err (the correction at the workspace's bottom row), mm.
    /// Absent: the paper's 10 mm (unused with `top_face`).
    #[serde(default = "default_eq16_max_err_mm")]
    pub eq16_max_err_mm: f64,
    /// Threads each frame's grey conversion and colour detection spread their rows and blobs
    /// over (1: the caller's only). Absent: 2.
    #[serde(default = "default_detect_threads")]
    pub detect_threads: u32,
    pub registration: Registration,
    pub grasp: GraspCheck,
    pub calibration: Calibration,
}

/// `[vision] position_method`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PositionMethod {
    /// The centre of the top face, its ray met with the plane of the cube tops.
    #[default]
    TopFace,
    /// The paper's equation 16: the whole blob's centroid shifted up the image in proportion
    /// to its row in the workspace, then its ray met with the plane of the cube tops.
    Eq16,
}

impl PositionMethod {
    pub fn name(self) -> &'static str {
        match self {
            PositionMethod::TopFace => "top_face",
            PositionMethod::Eq16 => "eq16",
        }
    }
}

fn default_detect_threads() -> u32 {
    2
}

/// The paper's max_err: "a max err of 1cm was found", mm.
fn default_eq16_max_err_mm() -> f64 {
    10.0
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Registration {
    /// Half-size of the corner refinement windows, px: first pass, second pass.
    pub coarse_window_px: u32,
    pub fine_window_px: u32,
    /// A refined corner further than this from its prediction is dropped, px.
    pub max_shift_px: f64,
    /// Before refining, the predicted grid is shifted by up to this much to meet the image's
    /// saddles, px, in steps of `search_step_px`.
    pub search_radius_px: f64,
    pub search_step_px: f64,
    /// Saddle check: samples this fraction of a square from the corner along the diagonals.
    pub saddle_offset_squares: f64,
    /// Saddle check: darkest light sample minus brightest dark sample, at least, grey levels.
    pub saddle_min_contrast: f64,
    /// Fewer surviving corners than this: the pose is not trusted.
    pub min_corners: u32,
    /// RANSAC inlier threshold, px.
    pub ransac_threshold_px: f64,
    /// A pose whose reprojection RMS exceeds this is rejected, px.
    pub max_rms_px: f64,
    /// The whole-board check samples the paper this far outside the squares, mm (inside the
    /// printed paper margin). The check's keys default to the shipped values, so a config
    /// written before them (a recording's) is judged the same way.
    #[serde(default = "default_paper_sample_mm")]
    pub paper_sample_mm: f64,
    /// The check compares a pose with its twins shifted by up to this many squares, count.
    #[serde(default = "default_twin_shift_squares")]
    pub twin_shift_squares: u32,
    /// The chosen pose must score this many samples above its best twin, count.
    #[serde(default = "default_min_score_lead")]
    pub min_score_lead: f64,
    /// The chosen pose's score over the samples in view, at least (cubes cover some), ratio.
    #[serde(default = "default_min_agreement")]
    pub min_agreement: f64,
    /// A last good pose is refined by the fine pass alone when the refined pose moves no
    /// board feature more than this from where the last pose put it; otherwise the coarse
    /// passes run first, px.
    #[serde(default = "default_fine_first_max_move_px")]
    pub fine_first_max_move_px: f64,
    /// With no earlier pose and FK's prediction off the board (a base bias turns the view
    /// about the base axis), predictions from FK with the base turned by up to this much,
    /// nearest first, deg; 0 = none (configs written before this key).
    #[serde(default)]
    pub cold_base_sweep_deg: f64,
    /// Step of that sweep, deg.
    #[serde(default = "default_cold_base_step_deg")]
    pub cold_base_step_deg: f64,
    /// The same sweep repeated with the wrist pitch turned by up to this much (a pitch bias
    /// or a bent bracket moves the view up or down the image), deg; 0 = none.
    #[serde(default)]
    pub cold_pitch_sweep_deg: f64,
    /// Step of the pitch sweep, deg.
    #[serde(default = "default_cold_pitch_step_deg")]
    pub cold_pitch_step_deg: f64,
}

fn default_paper_sample_mm() -> f64 {
    7.0
}

fn default_twin_shift_squares() -> u32 {
    2
}

fn default_min_score_lead() -> f64 {
    8.0
}

fn default_min_agreement() -> f64 {
    0.3
}

fn default_fine_first_max_move_px() -> f64 {
    1.5
}

/// A config without the sweep has no sweep; its step only needs to be valid.
fn default_cold_base_step_deg() -> f64 {
    1.0
}

/// As [`default_cold_base_step_deg`].
fn default_cold_pitch_step_deg() -> f64 {
    3.0
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// cornerSubPix half window, px (5 gives 11 x 11).
    pub subpix_window_px: u32,
    /// A view whose reprojection RMS exceeds this many times the median of all views is an
    /// outlier (and is dropped before the final fit).
    pub outlier_ratio: f64,
    /// ... and exceeds this absolute RMS, px.
    pub outlier_min_px: f64,
    /// Fewest usable views for a calibration.
    pub min_views: u32,
}

/// Problems of the `[vision]` section.
pub fn validate(config: &Config) -> Vec<Problem> {
    let v = &config.vision;
    let mut c = Checker::default();
    c.within("vision.cube_size_mm", v.cube_size_mm, 5.0, 100.0, "mm");
    c.within("vision.clahe_clip_limit", v.clahe_clip_limit, 0.5, 40.0, "");
    c.count("vision.clahe_tiles", v.clahe_tiles, 1, 64, "tiles per side");
    c.odd("vision.median_px", v.median_px, 1, 15);
    c.odd("vision.open_px", v.open_px, 1, 31);
    c.count("vision.detect_threads", v.detect_threads, 1, 16, "threads");
    c.within(
        "vision.board_margin_mm",
        v.board_margin_mm,
        0.0,
        100.0,
        "mm",
    );
    c.within(
        "vision.top_face_chroma_ratio",
        v.top_face_chroma_ratio,
        0.3,
        1.0,
        "(fraction)",
    );
    c.within(
        "vision.top_face_chroma_percentile",
        v.top_face_chroma_percentile,
        0.5,
        1.0,
        "(fraction)",
    );
    c.range("vision.top_area_ratio", v.top_area_ratio, 0.05, 10.0, "");
    c.within(
        "vision.top_area_good_tolerance",
        v.top_area_good_tolerance,
        0.0,
        1.0,
        "(fraction)",
    );
    c.within("vision.top_aspect_max", v.top_aspect_max, 1.0, 5.0, "");
    c.within(
        "vision.top_fill_min",
        v.top_fill_min,
        0.0,
        1.0,
        "(fraction)",
    );
    if v.glare_min_saturation == 0 {
        c.fail(
            "vision.glare_min_saturation",
            "0 would let grey pixels join a top face: use 1..255",
        );
    }
    c.within(
        "vision.blob_min_footprint_ratio",
        v.blob_min_footprint_ratio,
        0.0,
        1.0,
        "(fraction)",
    );
    c.range(
        "vision.whole_image_area_px",
        v.whole_image_area_px,
        1.0,
        f64::from(config.camera.width_px) * f64::from(config.camera.height_px),
        "px",
    );
    c.within("vision.eq16_max_err_mm", v.eq16_max_err_mm, 0.0, 50.0, "mm");

    let r = &v.registration;
    c.count(
        "vision.registration.coarse_window_px",
        r.coarse_window_px,
        2,
        40,
        "px",
    );
    c.count(
        "vision.registration.fine_window_px",
        r.fine_window_px,
        2,
        40,
        "px",
    );
    c.within(
        "vision.registration.max_shift_px",
        r.max_shift_px,
        1.0,
        200.0,
        "px",
    );
    c.within(
        "vision.registration.search_radius_px",
        r.search_radius_px,
        0.0,
        400.0,
        "px",
    );
    c.within(
        "vision.registration.search_step_px",
        r.search_step_px,
        1.0,
        20.0,
        "px",
    );
    c.within(
        "vision.registration.saddle_offset_squares",
        r.saddle_offset_squares,
        0.1,
        0.45,
        "squares",
    );
    c.within(
        "vision.registration.saddle_min_contrast",
        r.saddle_min_contrast,
        1.0,
        255.0,
        "grey levels",
    );
    let corners =
        config.board.squares_x.saturating_sub(1) * config.board.squares_y.saturating_sub(1);
    c.count(
        "vision.registration.min_corners",
        r.min_corners,
        6,
        u64::from(corners.max(6)),
        "corners",
    );
    c.within(
        "vision.registration.ransac_threshold_px",
        r.ransac_threshold_px,
        0.1,
        50.0,
        "px",
    );
    c.within(
        "vision.registration.max_rms_px",
        r.max_rms_px,
        0.01,
        20.0,
        "px",
    );
    c.within(
        "vision.registration.paper_sample_mm",
        r.paper_sample_mm,
        0.5,
        100.0,
        "mm",
    );
    c.count(
        "vision.registration.twin_shift_squares",
        r.twin_shift_squares,
        1,
        u64::from(config.board.squares_x.max(config.board.squares_y).max(1)),
        "squares",
    );
    c.within(
        "vision.registration.min_score_lead",
        r.min_score_lead,
        1.0,
        1000.0,
        "samples",
    );
    c.within(
        "vision.registration.min_agreement",
        r.min_agreement,
        0.0,
        1.0,
        "(ratio)",
    );
    c.within(
        "vision.registration.fine_first_max_move_px",
        r.fine_first_max_move_px,
        0.0,
        f64::from(r.fine_window_px),
        "px (at most vision.registration.fine_window_px; 0 turns the fine-first pass off)",
    );
    c.within(
        "vision.registration.cold_base_sweep_deg",
        r.cold_base_sweep_deg,
        0.0,
        30.0,
        "deg",
    );
    c.within(
        "vision.registration.cold_base_step_deg",
        r.cold_base_step_deg,
        0.1,
        10.0,
        "deg",
    );
    c.within(
        "vision.registration.cold_pitch_sweep_deg",
        r.cold_pitch_sweep_deg,
        0.0,
        30.0,
        "deg",
    );
    c.within(
        "vision.registration.cold_pitch_step_deg",
        r.cold_pitch_step_deg,
        0.5,
        10.0,
        "deg",
    );

    let k = &v.calibration;
    c.count(
        "vision.calibration.subpix_window_px",
        k.subpix_window_px,
        1,
        30,
        "px",
    );
    c.within(
        "vision.calibration.outlier_ratio",
        k.outlier_ratio,
        1.0,
        100.0,
        "",
    );
    c.within(
        "vision.calibration.outlier_min_px",
        k.outlier_min_px,
        0.0,
        100.0,
        "px",
    );
    c.count(
        "vision.calibration.min_views",
        k.min_views,
        3,
        1000,
        "views",
    );
    c.into_problems()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_section_is_valid_and_a_bad_value_is_named() {
        let mut config = crate::config::shipped();
        assert!(validate(&config).is_empty());
        config.vision.median_px = 4;
        config.vision.registration.max_rms_px = 0.0;
        let problems = validate(&config);
        let paths: Vec<&str> = problems.iter().map(|p| p.path.as_str()).collect();
        assert_eq!(
            paths,
            ["vision.median_px", "vision.registration.max_rms_px"]
        );
        assert!(
            problems[0].message.contains("odd"),
            "{}",
            problems[0].message
        );
    }

    #[test]
    fn a_config_written_before_the_board_check_gets_the_shipped_check() {
        let text = include_str!("../../config/visarm.toml");
        let keys = [
            "paper_sample_mm",
            "twin_shift_squares",
            "min_score_lead",
            "min_agreement",
            "fine_first_max_move_px",
        ];
        let old: String = text
            .lines()
            .filter(|l| !keys.iter().any(|k| l.starts_with(&format!("{k} ="))))
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(old.len() < text.len(), "the keys are in the shipped config");
        let old = crate::config::Config::parse(&old, std::path::Path::new("old.toml")).unwrap();
        assert_eq!(
            old.vision.registration,
            crate::config::shipped().vision.registration
        );
    }
}
