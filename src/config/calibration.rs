//! `[calibration]`: how `visarm calibrate-arm` chooses its views, paces the arm, what it
//! estimates and the limits a fit must meet before it is written.

use super::check::{Checker, Problem};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArmCalibration {
    /// Views the fit uses, count.
    pub views: u32,
    /// Further views held out of the fit to check it, count.
    pub held_out_views: u32,
    /// Candidate poses the views are chosen from, count.
    pub candidates: u32,
    /// Half-width of the candidates' spread of q1..q4 around the survey pose (with `aim`, of
    /// q1 and q4 around the angles that look at the board's centre), deg.
    pub span_deg: [f64; 4],
    /// Half-width of the candidates' spread of the wrist roll (q5) around the survey pose,
    /// deg (0: the roll stays).
    #[serde(default)]
    pub roll_span_deg: f64,
    /// Aim each candidate's base and wrist pitch at the board's centre before spreading them.
    #[serde(default)]
    pub aim: bool,
    /// The whole board (with its paper) this far inside the image at every view, px.
    pub view_margin_px: f64,
    /// A view whose registration rests on fewer board corners is not used, count.
    pub min_view_corners: u32,
    /// Frames registered at each view (the joints jitter between them), count.
    pub frames_per_view: u32,
    /// Pause between two frames of a view, ms.
    pub frame_gap_ms: u64,
    /// Pause at each view before the frame is taken, ms.
    pub settle_ms: u64,
    /// Also estimate the servo gains of q1..q4.
    pub estimate_gains: bool,
    /// Approach the views from alternate sides (each joint first past the view by this much,
    /// then back; 0 = straight), deg.
    pub approach_overshoot_deg: f64,
    /// Also estimate each joint's gear play (needs the alternate approach).
    pub estimate_play: bool,
    /// Also estimate the shoulder's compliance.
    pub estimate_compliance: bool,
    /// Also estimate the link lengths a2 and a3.
    pub estimate_links: bool,
    /// Also estimate every `[[dh]]` row's a, d and alpha (held by `tolerance`; with it
    /// `estimate_links` is moot).
    #[serde(default)]
    pub estimate_dh: bool,
    /// Also estimate the camera bracket (six numbers); the wrist pitch offset then cannot be
    /// told from the bracket's pitch.
    pub estimate_mount: bool,
    /// A fitted offset beyond this is refused, deg.
    pub max_offset_deg: f64,
    /// A fitted gain outside this is refused, ratio.
    pub gain_range: [f64; 2],
    /// A joint offset less sure than this standard deviation is refused, deg.
    pub max_sigma_deg: f64,
    /// A fit whose RMS residual (fitted or held-out views) is larger is refused, px.
    pub max_residual_px: f64,
    /// A direction of the scaled Jacobian weaker than this fraction of the strongest is
    /// unobservable, ratio.
    pub min_singular_ratio: f64,
    /// Most Levenberg–Marquardt iterations, count.
    pub max_iterations: u32,
    /// How far the running fit that chooses each next view may stray from the config.
    #[serde(default)]
    pub steer_prior: SteerPrior,
    /// The jaw fingers as a second target.
    #[serde(default)]
    pub jaws: JawTarget,
    /// The measurements' noise the reported fit weighs them by (generalised least squares).
    #[serde(default)]
    pub noise: NoiseModel,
    /// How far the arm may be off its drawing: the reported fit's prior on everything but
    /// the joint offsets (with `noise.enabled`).
    #[serde(default)]
    pub tolerance: Tolerance,
}

/// `[calibration.noise]`: what a frame's measurement errs by. The joints jitter anew in
/// every frame, and a joint's error moves every corner of the frame together: the fit
/// weighs each frame's residuals by their covariance (registration noise on each corner
/// plus the joints' jitter carried through the frame's Jacobian) instead of counting each
/// corner as independent, so the sigmas are honest and the weak direction weighs right.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseModel {
    /// Weigh by this model (off: ordinary least squares, sigmas from the residual).
    pub enabled: bool,
    /// Jitter of each true joint angle between frames, standard deviation, deg.
    pub joint_deg: f64,
    /// What a view's frames share, as a joint error of each joint (the registration's own
    /// bias at that pose), standard deviation, deg.
    pub view_joint_deg: f64,
    /// A floor under every joint offset's sigma: what the model does not carry and no
    /// number of views averages out (the registration's bias common to all views), deg.
    pub offset_floor_deg: f64,
    /// Noise of a registered board pose's corners, standard deviation, px.
    pub registration_px: f64,
    /// Noise of a finger outline (as four numbers per finger), standard deviation, px.
    pub jaw_px: f64,
    /// A fit whose weighed residual (chi-square) per degree of freedom is above this is
    /// refused: the model misses something the arm has, ratio.
    pub max_chi2_per_dof: f64,
}

impl Default for NoiseModel {
    /// Off (a config written before the noise model fits as it did).
    fn default() -> Self {
        NoiseModel {
            enabled: false,
            joint_deg: 0.1,
            view_joint_deg: 0.03,
            offset_floor_deg: 0.05,
            registration_px: 0.1,
            jaw_px: 0.5,
            max_chi2_per_dof: 3.0,
        }
    }
}

/// `[calibration.tolerance]`: one standard deviation of how far the arm may be off its
/// config, the prior of the reported fit (the joint offsets have none: the views alone
/// find them).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// A servo gain, ratio.
    pub gain: f64,
    /// Half a joint's gear play, deg.
    pub half_play_deg: f64,
    /// The shoulder's compliance, deg/(kg m).
    pub compliance_deg_per_kg_m: f64,
    /// A DH link length a, mm.
    pub a_mm: f64,
    /// A DH link offset d, mm.
    pub d_mm: f64,
    /// A DH twist alpha, deg.
    pub alpha_deg: f64,
    /// The camera bracket's translation, mm.
    pub mount_mm: f64,
    /// The camera bracket's rotation, deg.
    pub mount_deg: f64,
}

impl Default for Tolerance {
    /// The shipped config's values.
    fn default() -> Self {
        Tolerance {
            gain: 0.05,
            half_play_deg: 1.0,
            compliance_deg_per_kg_m: 20.0,
            a_mm: 3.0,
            d_mm: 3.0,
            alpha_deg: 1.0,
            mount_mm: 5.0,
            mount_deg: 3.0,
        }
    }
}

/// `[calibration.jaws]`: the jaw fingers, which ride on the wrist as the camera does, as a
/// second target: where they appear in each view pins the camera bracket against the tool
/// (the board alone cannot tell the bracket's roll from the wrist pitch offset).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JawTarget {
    /// Measure the fingers' outlines in every frame they stand clear of the board's squares.
    pub enabled: bool,
    /// Gap between the open jaws (the calibration moves with them open), mm.
    pub open_gap_mm: f64,
    /// A pixel darker than this near a predicted finger is finger, grey level (0..255).
    pub max_grey: u8,
    /// The fingers are sought this far around where the config's model puts them, px.
    pub search_px: f64,
    /// Outline points closer than this to the image's edge are not used (the edge cuts the
    /// fingers there), px.
    pub border_px: f64,
    /// One outline point in this many is used, count.
    pub point_step: u32,
    /// A dark blob smaller than this is not a finger, px.
    pub min_area_px: u32,
}

impl Default for JawTarget {
    /// Off (a config written before the jaws were a target).
    fn default() -> Self {
        JawTarget {
            enabled: false,
            open_gap_mm: 50.0,
            max_grey: 90,
            search_px: 150.0,
            border_px: 4.0,
            point_step: 3,
            min_area_px: 300,
        }
    }
}

/// The running fit that chooses each next view (never the reported fit) is held near the
/// config's values by these standard deviations: two or three views cannot pin a dozen
/// parameters, and an unpinned fit aims the next view off the board.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SteerPrior {
    /// A joint offset, deg.
    pub offset_deg: f64,
    /// A servo gain, ratio.
    pub gain: f64,
    /// Half a joint's gear play, deg.
    pub half_play_deg: f64,
    /// The shoulder's compliance, deg/(kg m).
    pub compliance_deg_per_kg_m: f64,
    /// A link length, mm.
    pub a_mm: f64,
    /// The camera bracket's translation, mm.
    pub mount_mm: f64,
    /// The camera bracket's rotation, deg.
    pub mount_deg: f64,
    /// The pixel noise of a registered view the prior is weighed against, px.
    pub pixel_noise_px: f64,
}

impl Default for SteerPrior {
    /// The shipped config's values.
    fn default() -> Self {
        SteerPrior {
            offset_deg: 8.0,
            gain: 0.05,
            half_play_deg: 1.0,
            compliance_deg_per_kg_m: 20.0,
            a_mm: 3.0,
            mount_mm: 5.0,
            mount_deg: 3.0,
            pixel_noise_px: 1.0,
        }
    }
}

impl Default for ArmCalibration {
    /// The shipped config's values (a config written before calibration gets them).
    fn default() -> Self {
        ArmCalibration {
            views: 10,
            held_out_views: 2,
            candidates: 200,
            span_deg: [14.0, 10.0, 10.0, 14.0],
            aim: false,
            roll_span_deg: 0.0,
            view_margin_px: 40.0,
            min_view_corners: 30,
            frames_per_view: 3,
            frame_gap_ms: 100,
            settle_ms: 400,
            approach_overshoot_deg: 2.0,
            estimate_play: true,
            estimate_gains: false,
            estimate_compliance: false,
            estimate_links: false,
            estimate_mount: false,
            max_offset_deg: 15.0,
            gain_range: [0.9, 1.1],
            max_sigma_deg: 0.6,
            max_residual_px: 2.0,
            min_singular_ratio: 1e-4,
            max_iterations: 50,
            steer_prior: SteerPrior::default(),
            jaws: JawTarget::default(),
            estimate_dh: false,
            noise: NoiseModel::default(),
            tolerance: Tolerance::default(),
        }
    }
}

/// Problems of the `[calibration]` section.
pub(super) fn validate(a: &ArmCalibration) -> Vec<Problem> {
    let mut c = Checker::default();
    c.count("calibration.views", a.views, 3, 60, "views");
    c.count(
        "calibration.held_out_views",
        a.held_out_views,
        0,
        20,
        "views",
    );
    c.count("calibration.candidates", a.candidates, 10, 5000, "poses");
    for (i, v) in a.span_deg.into_iter().enumerate() {
        c.within(&format!("calibration.span_deg[{i}]"), v, 0.0, 60.0, "deg");
    }
    c.within(
        "calibration.approach_overshoot_deg",
        a.approach_overshoot_deg,
        0.0,
        10.0,
        "deg",
    );
    c.within(
        "calibration.view_margin_px",
        a.view_margin_px,
        0.0,
        300.0,
        "px",
    );
    c.count(
        "calibration.min_view_corners",
        a.min_view_corners,
        6,
        500,
        "corners",
    );
    c.count(
        "calibration.frames_per_view",
        a.frames_per_view,
        1,
        20,
        "frames",
    );
    c.count("calibration.frame_gap_ms", a.frame_gap_ms, 0, 5_000, "ms");
    c.count("calibration.settle_ms", a.settle_ms, 0, 10_000, "ms");
    c.within(
        "calibration.max_offset_deg",
        a.max_offset_deg,
        0.0,
        45.0,
        "deg",
    );
    c.range("calibration.gain_range", a.gain_range, 0.5, 1.5, "");
    c.within(
        "calibration.max_sigma_deg",
        a.max_sigma_deg,
        0.001,
        10.0,
        "deg",
    );
    c.within(
        "calibration.max_residual_px",
        a.max_residual_px,
        0.01,
        50.0,
        "px",
    );
    c.within(
        "calibration.min_singular_ratio",
        a.min_singular_ratio,
        1e-12,
        0.1,
        "",
    );
    c.count(
        "calibration.max_iterations",
        a.max_iterations,
        1,
        1000,
        "iterations",
    );
    let p = &a.steer_prior;
    for (key, v, max, unit) in [
        ("offset_deg", p.offset_deg, 45.0, "deg"),
        ("gain", p.gain, 0.5, ""),
        ("half_play_deg", p.half_play_deg, 10.0, "deg"),
        (
            "compliance_deg_per_kg_m",
            p.compliance_deg_per_kg_m,
            500.0,
            "deg/(kg m)",
        ),
        ("a_mm", p.a_mm, 50.0, "mm"),
        ("mount_mm", p.mount_mm, 50.0, "mm"),
        ("mount_deg", p.mount_deg, 30.0, "deg"),
        ("pixel_noise_px", p.pixel_noise_px, 20.0, "px"),
    ] {
        c.within(
            &format!("calibration.steer_prior.{key}"),
            v,
            1e-6,
            max,
            unit,
        );
    }
    c.within(
        "calibration.roll_span_deg",
        a.roll_span_deg,
        0.0,
        90.0,
        "deg",
    );
    let n = &a.noise;
    for (key, v, max, unit) in [
        ("joint_deg", n.joint_deg, 5.0, "deg"),
        ("view_joint_deg", n.view_joint_deg, 5.0, "deg"),
        ("offset_floor_deg", n.offset_floor_deg, 5.0, "deg"),
        ("registration_px", n.registration_px, 10.0, "px"),
        ("jaw_px", n.jaw_px, 20.0, "px"),
        ("max_chi2_per_dof", n.max_chi2_per_dof, 1000.0, ""),
    ] {
        c.within(&format!("calibration.noise.{key}"), v, 1e-6, max, unit);
    }
    let t = &a.tolerance;
    for (key, v, max, unit) in [
        ("gain", t.gain, 0.5, ""),
        ("half_play_deg", t.half_play_deg, 10.0, "deg"),
        (
            "compliance_deg_per_kg_m",
            t.compliance_deg_per_kg_m,
            500.0,
            "deg/(kg m)",
        ),
        ("a_mm", t.a_mm, 50.0, "mm"),
        ("d_mm", t.d_mm, 50.0, "mm"),
        ("alpha_deg", t.alpha_deg, 30.0, "deg"),
        ("mount_mm", t.mount_mm, 50.0, "mm"),
        ("mount_deg", t.mount_deg, 30.0, "deg"),
    ] {
        c.within(&format!("calibration.tolerance.{key}"), v, 1e-6, max, unit);
    }
    let j = &a.jaws;
    c.within(
        "calibration.jaws.open_gap_mm",
        j.open_gap_mm,
        0.0,
        200.0,
        "mm",
    );
    c.count(
        "calibration.jaws.max_grey",
        u32::from(j.max_grey),
        1,
        254,
        "grey levels",
    );
    c.within("calibration.jaws.search_px", j.search_px, 0.0, 500.0, "px");
    c.within("calibration.jaws.border_px", j.border_px, 0.0, 100.0, "px");
    c.count(
        "calibration.jaws.point_step",
        j.point_step,
        1,
        100,
        "points",
    );
    c.into_problems()
}
