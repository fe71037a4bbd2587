//! `visarm fk`: joint angles in, tool point and approach axis out.

use super::values::JointList;
use super::write_out;
use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use crate::kinematics::Arm;
use std::io::Write;

#[derive(Debug, clap::Args)]
pub struct FkArgs {
    /// DH joint angles q1,q2,q3,q4[,q5] in degrees (q5 defaults to the IK wrist roll).
    #[arg(long, allow_hyphen_values = true, value_name = "DEG,..")]
    pub joints: JointList,
    /// Print JSON: {"position_mm":[x,y,z],"approach":[ax,ay,az]}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(config: &Config, args: &FkArgs, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    let q = args.joints.resolve(config.ik.wrist_roll_deg);
    let arm = Arm::from_config(config);
    let tool = arm.chain.tool(&q);
    let (p, a) = (tool.position_mm, tool.approach);
    let text = if args.json {
        let json = serde_json::json!({
            "position_mm": [p.x, p.y, p.z],
            "approach": [a.x, a.y, a.z],
        });
        format!("{json}\n")
    } else {
        let mut s = format!(
            "tool point (mm): x {:8.2}  y {:8.2}  z {:8.2}\napproach axis:   x {:8.3}  y {:8.3}  z {:8.3}\n",
            p.x, p.y, p.z, a.x, a.y, a.z
        );
        if let Some(v) = arm.limit_violation(&q) {
            s.push_str(&format!("note: {v}\n"));
        }
        s
    };
    write_out(out, &text)?;
    Ok(ExitCode::Ok)
}
