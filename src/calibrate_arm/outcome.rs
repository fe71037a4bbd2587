//! What a calibration's measurements come to: the fit, its judgement (with the named poses
//! checked against the new values), and the config as it would be written, as edits (the
//! CLI's `--write` and the console's save both write these).

use super::judge::{Judged, Limits, judge};
use super::model::{Param, View};
use super::setup::{nominal, nominal_params, params_to_estimate};
use super::solve::{Fit, FitSettings, fit};
use super::survey_pose::{SurveyMove, reachable, reachable_survey};
use super::tool_sigma::{ToolSigma, tool_sigma};
use crate::config::Config;
use crate::config::edit::Edit;
use crate::joint::{ArmJointsDeg, Joint};
use crate::servo::Gate;
use nalgebra::{Translation3, UnitQuaternion};
use std::path::PathBuf;

/// What the arm measured.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Views fitted and held out (each of `calibration.frames_per_view` frames).
    pub views_fitted: u32,
    pub views_held: u32,
    pub fitted: Vec<View>,
    pub held_out: Vec<View>,
    /// Views whose board was not registered, and why.
    pub missed: Vec<(ArmJointsDeg, String)>,
    /// The rig's time from the first move to the last, s.
    pub arm_time_s: f64,
}

/// The fit, its judgement, why it must not be written, and the backup when it was.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub fit: Fit,
    pub judged: Judged,
    /// The fit's uncertainty carried to the tool at the pick poses.
    pub tool_sigma: Option<ToolSigma>,
    pub refusals: Vec<String>,
    /// The survey pose moved within the arm's reach with the new values, written with them.
    pub survey_move: Option<SurveyMove>,
    pub backup: Option<PathBuf>,
}

impl Outcome {
    /// Everything a write changes: the fit's [`edits`] and a moved survey pose.
    pub fn edits(&self, config: &Config) -> Vec<Edit> {
        let mut out = edits(config, &self.fit);
        if let Some(m) = &self.survey_move {
            for (i, (a, b)) in m.from_deg.iter().zip(&m.to_deg).enumerate() {
                if a != b {
                    out.push(Edit::new(format!("poses.survey_deg[{i}]"), *b, 1));
                }
            }
        }
        out
    }

    /// `config` as it would be with [`Outcome::edits`] written.
    pub fn config(&self, config: &Config) -> Config {
        written(config, &self.fit, self.survey_move.as_ref())
    }
}

/// `config` with the fit and a moved survey pose in it.
fn written(config: &Config, fit: &Fit, survey_move: Option<&SurveyMove>) -> Config {
    let mut new = with_fit(config, fit);
    if let Some(m) = survey_move {
        new.poses.survey_deg = m.to_deg;
    }
    new
}

/// The config edits a fit makes: joint offsets, and what else it estimated that the config
/// holds (servo gains into `joints.*.gain`, added where the file has none yet; the gear play
/// is reported only).
pub fn edits(config: &Config, fit: &Fit) -> Vec<Edit> {
    let mut out = Vec::new();
    let mut mount = false;
    for e in &fit.estimates {
        match e.param {
            Param::Offset(j) => out.push(Edit::new(
                format!("joints.{}.offset_deg", j.key()),
                e.value,
                2,
            )),
            Param::Compliance => out.push(Edit::new(
                "pick.shoulder_compliance_deg_per_kg_m",
                e.value,
                1,
            )),
            Param::LinkA(i) => out.push(Edit::new(format!("dh[{i}].a_mm"), e.value, 2)),
            Param::LinkD(i) => out.push(Edit::new(format!("dh[{i}].d_mm"), e.value, 2)),
            Param::Alpha(i) => out.push(Edit::new(format!("dh[{i}].alpha_deg"), e.value, 3)),
            Param::Gain(j) => out.push(Edit::or_insert(
                format!("joints.{}.gain", j.key()),
                e.value,
                4,
            )),
            Param::Mount(_) => mount = true,
            Param::HalfPlay(_) => {}
        }
    }
    if mount {
        let (t, rpy) = mount_with(config, &fit.params.mount_error);
        for (i, v) in t.into_iter().enumerate() {
            out.push(Edit::new(format!("camera.mount.translation_mm[{i}]"), v, 2));
        }
        for (i, v) in rpy.into_iter().enumerate() {
            out.push(Edit::new(
                format!("camera.mount.rotation_rpy_deg[{i}]"),
                v,
                3,
            ));
        }
    }
    out
}

/// `[camera.mount]` with a bracket error (translation mm, then roll/pitch/yaw about the
/// camera's own axes, deg) folded in.
fn mount_with(config: &Config, error: &[f64; 6]) -> ([f64; 3], [f64; 3]) {
    let m = &config.camera.mount;
    let [r, p, y] = m.rotation_rpy_deg.map(f64::to_radians);
    let [ex, ey, ez, er, ep, eyaw] = *error;
    let rotation = UnitQuaternion::from_euler_angles(r, p, y)
        * UnitQuaternion::from_euler_angles(er.to_radians(), ep.to_radians(), eyaw.to_radians());
    let t = Translation3::new(
        m.translation_mm[0] + ex,
        m.translation_mm[1] + ey,
        m.translation_mm[2] + ez,
    );
    let (nr, np, ny) = rotation.euler_angles();
    (
        [t.x, t.y, t.z],
        [nr.to_degrees(), np.to_degrees(), ny.to_degrees()],
    )
}

/// `config` as it would be with the fit written.
pub fn with_fit(config: &Config, fit: &Fit) -> Config {
    let mut new = config.clone();
    for e in &fit.estimates {
        match e.param {
            Param::Offset(j) => new.joints.get_mut(j).offset_deg = e.value,
            Param::Compliance => new.pick.shoulder_compliance_deg_per_kg_m = e.value,
            Param::LinkA(i) => {
                if let Some(row) = new.dh.get_mut(i) {
                    row.a_mm = e.value;
                }
            }
            Param::LinkD(i) => {
                if let Some(row) = new.dh.get_mut(i) {
                    row.d_mm = e.value;
                }
            }
            Param::Alpha(i) => {
                if let Some(row) = new.dh.get_mut(i) {
                    row.alpha_deg = e.value;
                }
            }
            Param::Gain(j) => new.joints.get_mut(j).gain = e.value,
            Param::Mount(_) | Param::HalfPlay(_) => {}
        }
    }
    if fit
        .estimates
        .iter()
        .any(|e| matches!(e.param, Param::Mount(_)))
    {
        let (t, rpy) = mount_with(config, &fit.params.mount_error);
        new.camera.mount.translation_mm = t;
        new.camera.mount.rotation_rpy_deg = rpy;
    }
    new
}

/// The fit of the measured views and its judgement, with the named poses checked against
/// the new offsets.
pub fn outcome(config: &Config, m: &Measured) -> Outcome {
    let model = nominal(config);
    let start = nominal_params(config);
    let params = params_to_estimate(config);
    let c = &config.calibration;
    let settings = FitSettings {
        max_iterations: c.max_iterations as usize,
        min_singular_ratio: c.min_singular_ratio,
        prior: None,
        noise: c.noise.enabled.then(|| c.noise.clone()),
        tolerance: c.noise.enabled.then(|| c.tolerance.clone()),
    };
    let fit = fit(&model, &start, &params, &m.fitted, &settings);
    let limits = Limits {
        required: vec![
            Joint::Base,
            Joint::Shoulder,
            Joint::Elbow,
            Joint::WristPitch,
        ],
        max_offset_deg: c.max_offset_deg,
        gain_range: c.gain_range,
        max_sigma_deg: c.max_sigma_deg,
        max_residual_px: c.max_residual_px,
        noise: c.noise.enabled.then(|| c.noise.clone()),
    };
    let mut judged = judge(&model, &start, &fit, &m.fitted, &m.held_out, &limits);
    if m.views_fitted < 3 {
        judged.refusals.push(format!(
            "only {} views registered: too few to fit",
            m.views_fitted
        ));
    }
    // A survey pose at a limit (the shipped one holds the wrist pitch at 90 deg) moves
    // within reach, if a pose near it still shows the board; the home pose never moves.
    let survey_move = match reachable_survey(&with_fit(config, &fit)) {
        Ok(m) => m,
        Err(why) => {
            judged.refusals.push(format!(
                "the survey pose would be unreachable and no pose near it sees the board: {why}"
            ));
            None
        }
    };
    let new = written(config, &fit, survey_move.as_ref());
    if let Err(r) = reachable(&Gate::from_config(&new), &new, &config.poses.home_deg) {
        judged
            .refusals
            .push(format!("the home pose would be unreachable: {r}"));
    }
    Outcome {
        tool_sigma: tool_sigma(&model, &fit, &new),
        refusals: judged.refusals.clone(),
        fit,
        judged,
        survey_move,
        backup: None,
    }
}
