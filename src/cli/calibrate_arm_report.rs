//! `visarm calibrate-arm`'s answer (text or JSON) and its `--write`: the fitted values as
//! config edits, saved with comments kept, atomically, with a backup.

use super::CommandError;
use crate::calibrate_arm::{Measured, Outcome, Param};
use crate::config::Config;
use crate::config::edit::save;
use crate::exit::ExitCode;
use crate::joint::Joint;
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

/// Writes the fit into the config at `path`; the backup's path.
pub fn write_fit(config: &Config, path: &Path, outcome: &Outcome) -> Result<PathBuf, CommandError> {
    save(path, &outcome.edits(config)).map_err(|e| {
        // A read-only config or a `.bak` that is a link is bad input, as `calibrate --write`
        // says it; a write that failed midway is a fault.
        let code = if e.is_refusal() {
            ExitCode::BadInput
        } else {
            ExitCode::Fault
        };
        CommandError::new(code, format!("cannot write the calibration: {e}"))
    })
}

fn round(v: f64, decimals: i32) -> f64 {
    let k = 10f64.powi(decimals);
    (v * k).round() / k
}

/// The answer, JSON or text. `truth` is the simulator's true offsets (a report only).
pub fn answer(
    config: &Config,
    m: &Measured,
    o: &Outcome,
    truth: Option<&[f64; 5]>,
    json_out: bool,
) -> Result<String, CommandError> {
    let fit = &o.fit;
    let mut offsets = Map::new();
    let mut sigmas = Map::new();
    let mut others = Vec::new();
    for e in &fit.estimates {
        match e.param {
            Param::Offset(j) => {
                offsets.insert(j.key().into(), json!(round(e.value, 3)));
                sigmas.insert(j.key().into(), json!(round(e.sigma, 3)));
            }
            p => others.push(json!({
                "name": p.name(),
                "value": round(e.value, 4),
                "sigma": round(e.sigma, 4),
                "from_prior": e.from_prior,
            })),
        }
    }
    let unobservable: Vec<Value> = fit
        .unobservable
        .iter()
        .map(|u| {
            json!({
                "name": u.param.name(),
                "confounded_with": u.confounded_with.iter().map(Param::name).collect::<Vec<_>>(),
            })
        })
        .collect();
    let j = &o.judged;
    let mut value = json!({
        "offsets_deg": offsets,
        "sigma_deg": sigmas,
        "estimates": others,
        "unobservable": unobservable,
        "residual_px": {"before": round(fit.rms_before_px, 3), "after": round(fit.rms_after_px, 3)},
        "residual_mm": {"before": round(j.camera_mm[0], 3), "after": round(j.camera_mm[1], 3)},
        "residual_deg": {"before": round(j.camera_deg[0], 3), "after": round(j.camera_deg[1], 3)},
        "held_out": {
            "views": m.views_held,
            "residual_px": j.held_out_px.map(|[b, a]| json!({"before": round(b, 3), "after": round(a, 3)})),
            "residual_mm": j.held_out_mm.map(|v| round(v, 3)),
            "chi2_per_number": j.held_out_chi2.map(|v| round(v, 3)),
        },
        "jaws": {
            "frames": m.fitted.iter().filter(|v| !v.jaws.is_empty()).count(),
            "residual_px": fit.jaw_rms_px.map(|[b, a]| json!({"before": round(b, 3), "after": round(a, 3)})),
        },
        "tool_sigma_mm": o.tool_sigma.map(|t| json!({"max": round(t.max_mm, 3), "poses": t.poses, "bins_max": t.bins_max_mm.map(|v| round(v, 3))})),
        "condition_number": round(fit.condition_number, 2),
        "chi2_per_dof": fit.chi2_per_dof.map(|c| round(c, 3)),
        "views": m.views_fitted,
        "frames": m.fitted.len(),
        "views_missed": m.missed.iter().map(|(q, why)| json!({"joints_deg": q, "reason": why})).collect::<Vec<_>>(),
        "iterations": fit.iterations,
        "arm_time_s": round(m.arm_time_s, 1),
        "written": o.backup.is_some(),
        "backup": o.backup.as_ref().map(|p| p.display().to_string()),
        "refusals": o.refusals,
        "survey_moved": o.survey_move.as_ref().map(|m| json!({
            "from_deg": m.from_deg,
            "to_deg": m.to_deg,
            "why": m.why,
        })),
    });
    if let (Some(t), Some(obj)) = (truth, value.as_object_mut()) {
        let truth: Map<String, Value> = Joint::ARM
            .iter()
            .zip(t)
            .map(|(j, v)| (j.key().to_string(), json!(v)))
            .collect();
        obj.insert("sim_truth_offsets_deg".into(), Value::Object(truth));
    }
    if json_out {
        return Ok(format!("{value}\n"));
    }
    let mut s = format!(
        "views: {} fitted, {} held out, {} not registered; arm time {:.1} s\n",
        m.views_fitted,
        m.views_held,
        m.missed.len(),
        m.arm_time_s
    );
    for e in &fit.estimates {
        let now = match e.param {
            Param::Offset(j) => format!(" (config {:.2})", config.joints.get(j).offset_deg),
            Param::Gain(j) => format!(" (config {:.4})", config.joints.get(j).gain),
            _ => String::new(),
        };
        s.push_str(&format!(
            "  {:<36} {:>10.3} ± {:.3}{now}\n",
            e.param.name(),
            e.value,
            e.sigma
        ));
    }
    for u in &fit.unobservable {
        let with: Vec<String> = u.confounded_with.iter().map(Param::name).collect();
        s.push_str(&format!(
            "  {:<36} not observable{}\n",
            u.param.name(),
            if with.is_empty() {
                String::new()
            } else {
                format!(" (cannot be told from {})", with.join(", "))
            }
        ));
    }
    s.push_str(&format!(
        "residual: {:.2} px -> {:.2} px RMS; camera {:.2} mm / {:.2} deg -> {:.2} mm / {:.2} deg\n",
        fit.rms_before_px,
        fit.rms_after_px,
        j.camera_mm[0],
        j.camera_deg[0],
        j.camera_mm[1],
        j.camera_deg[1]
    ));
    if let Some([b, a]) = fit.jaw_rms_px {
        s.push_str(&format!(
            "jaws: {} frames, outline {b:.2} px -> {a:.2} px RMS\n",
            m.fitted.iter().filter(|v| !v.jaws.is_empty()).count()
        ));
    }
    if let (Some([b, a]), Some(mm)) = (j.held_out_px, j.held_out_mm) {
        s.push_str(&format!(
            "held-out views: {b:.2} px -> {a:.2} px RMS, camera {mm:.2} mm\n"
        ));
    }
    if let Some(t) = o.tool_sigma {
        s.push_str(&format!(
            "tool point at {} pick poses: sigma up to {:.2} mm; at the bins {}\n",
            t.poses,
            t.max_mm,
            t.bins_max_mm
                .map_or("not reached".to_string(), |v| format!("{v:.2} mm"))
        ));
    }
    s.push_str(&format!(
        "condition number of the identification Jacobian: {:.1}\n",
        fit.condition_number
    ));
    if let Some(t) = truth {
        s.push_str(&format!(
            "simulator's true offsets: {}\n",
            t.iter()
                .map(|v| format!("{v:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if let Some(m) = &o.survey_move {
        s.push_str(&format!(
            "survey pose moved within reach: {} (as it was: {})\n",
            m.describe(),
            m.why
        ));
    }
    match (&o.backup, o.refusals.is_empty()) {
        (Some(b), _) => s.push_str(&format!(
            "written (previous config kept as {})\n",
            b.display()
        )),
        (None, true) => s.push_str("not written (give --write to store it)\n"),
        (None, false) => s.push_str(&format!("not writable: {}\n", o.refusals.join("; "))),
    }
    Ok(s)
}
