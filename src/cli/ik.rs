//! `visarm ik`: every IK candidate for a target, and the one the console would use.

use super::values::{JointList, PointMm, finite};
use super::write_out;
use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use crate::kinematics::{Arm, IkCandidate, IkSolution};
use std::collections::BTreeMap;
use std::io::Write;

#[derive(Debug, clap::Args)]
pub struct IkArgs {
    /// Tool point x,y,z in millimetres, robot frame.
    #[arg(long, allow_hyphen_values = true, value_name = "X,Y,Z")]
    pub target: PointMm,
    /// Approach pitch below horizontal in degrees (90 = straight down); default: sweep.
    #[arg(long, allow_hyphen_values = true, value_name = "DEG", value_parser = finite)]
    pub pitch: Option<f64>,
    /// Current pose q1,..,q5 for the smallest-motion tie-break (default: home pose).
    #[arg(long, allow_hyphen_values = true, value_name = "DEG,..")]
    pub from: Option<JointList>,
    /// Print JSON with every candidate.
    #[arg(long)]
    pub json: bool,
    /// Rows of usable candidates in the text table.
    #[arg(long, default_value_t = 8)]
    pub rows: usize,
}

pub fn run(config: &Config, args: &IkArgs, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    let PointMm(target) = args.target;
    let from = args.from.map(|list| list.resolve(config.ik.wrist_roll_deg));
    let solution = Arm::from_config(config).solve(target, args.pitch, from.as_ref());
    let text = if args.json {
        format!("{}\n", to_json(&solution))
    } else {
        table(&solution, args.rows)
    };
    write_out(out, &text)?;
    Ok(if solution.chosen.is_some() {
        ExitCode::Ok
    } else {
        ExitCode::Unreachable
    })
}

fn candidate_json(c: &IkCandidate) -> serde_json::Value {
    serde_json::json!({
        "joints_deg": c.joints_deg,
        "pitch_deg": c.pitch_deg,
        "branch": c.branch.to_string(),
        "fk_error_mm": c.fk_error_mm,
        "within_limits": c.within_limits,
        "rejected": c.rejected.as_ref().map(ToString::to_string),
    })
}

pub fn to_json(s: &IkSolution) -> serde_json::Value {
    serde_json::json!({
        "target_mm": s.target_mm,
        "candidates": s.candidates.iter().map(candidate_json).collect::<Vec<_>>(),
        "chosen": s.chosen,
    })
}

fn row(index: usize, c: &IkCandidate, mark: &str) -> String {
    let q = c.joints_deg.map_or_else(
        || "-".repeat(39),
        |q| q.map(|v| format!("{v:7.2}")).join(" "),
    );
    let err = c
        .fk_error_mm
        .map_or_else(|| "-".into(), |e| format!("{e:.4}"));
    format!(
        "{mark}{index:>5}  {:<17} {:>7.2}  {q}  {err:>8}\n",
        c.branch.to_string(),
        c.pitch_deg
    )
}

/// A readable summary: the chosen candidate, the best usable ones and what rejected the rest.
fn table(s: &IkSolution, rows: usize) -> String {
    use crate::number_text::fixed;
    let [x, y, z] = s.target_mm;
    let mut text = format!(
        "target (mm): x {}  y {}  z {}\n",
        fixed(x, 2),
        fixed(y, 2),
        fixed(z, 2)
    );
    let usable: Vec<(usize, &IkCandidate)> = s
        .candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.is_usable())
        .collect();
    text.push_str(&format!(
        "{} candidates, {} usable\n",
        s.candidates.len(),
        usable.len()
    ));
    text.push_str(
        "      #  branch              pitch       q1      q2      q3      q4      q5    fk err\n",
    );
    let chosen = s.chosen.and_then(|i| s.candidates.get(i).map(|c| (i, c)));
    let mut by_steepness = usable;
    let steep = |c: &IkCandidate| (c.pitch_deg - 90.0).abs();
    by_steepness.sort_by(|a, b| steep(a.1).total_cmp(&steep(b.1)));
    let shown = chosen.into_iter().chain(
        by_steepness
            .into_iter()
            .filter(|(i, _)| Some(*i) != s.chosen)
            .take(rows.saturating_sub(1)),
    );
    for (i, c) in shown {
        let mark = if Some(i) == s.chosen { "*" } else { " " };
        text.push_str(&row(i, c, mark));
    }
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    for r in s.candidates.iter().filter_map(|c| c.rejected.as_ref()) {
        *reasons.entry(r.kind()).or_default() += 1;
    }
    for (reason, n) in reasons {
        text.push_str(&format!("rejected {n:>4}: {reason}\n"));
    }
    match s.chosen_candidate() {
        Some(c) => text.push_str(&format!(
            "chosen (*): {} at pitch {:.2} deg\n",
            c.branch, c.pitch_deg
        )),
        None => text.push_str(
            "unreachable: no candidate is inside the joint limits and passes the FK check\n",
        ),
    }
    text
}
