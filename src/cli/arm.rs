//! `visarm arm`: one-shot commands to a real (or simulated) arm through the servo driver and
//! the safety gate.

use super::write_out;
use crate::config::{Backend, Config};
use crate::exit::{CommandError, ExitCode};
use crate::joint::JointList;
use crate::servo::{
    BusError, BusSettings, Gate, Progress, SerialTransport, ServoBus, Target, Transport,
};
use crate::sim::backend::{SimOptions, SimRig};
use crate::time_scale::TimeScale;
use std::io::Write;

#[derive(Debug, clap::Args)]
pub struct ArmArgs {
    /// Serial port of the arm (default: the built-in simulator when the config says
    /// backend = "sim", else [serial].port).
    #[arg(long, value_name = "PATH")]
    pub port: Option<String>,
    /// Only for a `visarm sim device --time-scale F`: F wall seconds per modelled second (1 = a real arm).
    #[arg(long, default_value_t = TimeScale::REAL_TIME, value_name = "F")]
    pub time_scale: TimeScale,
    #[command(subcommand)]
    pub command: ArmCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum ArmCommand {
    /// Read the angles: {"servo_deg":[6],"joints_deg":[5],"gripper_deg":g} with --json.
    Get {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Move through the safety gate and wait until done: {"sent":[..],"completed":true}.
    Set(SetArgs),
}

#[derive(Debug, clap::Args)]
pub struct SetArgs {
    /// DH joint angles q1,q2,q3,q4[,q5] in degrees (q5 defaults to the IK wrist roll).
    #[arg(long, allow_hyphen_values = true, value_name = "DEG,..")]
    pub joints: JointList,
    /// `open`, `closed` or an angle in degrees (default: keep the gripper as it is).
    #[arg(long, allow_hyphen_values = true, value_name = "open|closed|DEG")]
    pub gripper: Option<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(config: &Config, args: &ArmArgs, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    let settings = BusSettings::from_config(config).with_time_scale(args.time_scale.factor());
    // An explicit port is always the serial line; without one the config's backend decides.
    let link = match (&args.port, config.backend) {
        (Some(port), _) => Link::Serial(port.clone()),
        (None, Backend::Serial) => Link::Serial(config.serial.port.clone()),
        (None, Backend::Sim) => Link::Sim,
    };
    match link {
        Link::Serial(port) => {
            let open = || {
                let t = SerialTransport::from_config(&port, &config.serial)
                    .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
                ServoBus::open(t, settings).map_err(fault)
            };
            command(config, args, open, out)
        }
        Link::Sim => {
            let open = || {
                let sim = config.sim.as_ref().ok_or_else(|| {
                    CommandError::bad_input(
                        "backend = \"sim\" needs a [sim] section in the config, or give --port",
                    )
                })?;
                let rig = SimRig::new(config, &SimOptions::from_sim(sim))
                    .map_err(|e| CommandError::bad_input(e.to_string()))?;
                ServoBus::open(rig, BusSettings::from_config(config)).map_err(fault)
            };
            command(config, args, open, out)
        }
    }
}

/// Where the one-shot command goes.
enum Link {
    Serial(String),
    /// The built-in simulator, in-process: a fresh rig each call, on a simulated clock.
    Sim,
}

fn command<T: Transport>(
    config: &Config,
    args: &ArmArgs,
    open: impl FnOnce() -> Result<ServoBus<T>, CommandError>,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    match &args.command {
        ArmCommand::Get { json } => get(config, open()?, *json, out),
        ArmCommand::Set(set_args) => set(config, open, set_args, out),
    }
}

fn fault(e: BusError) -> CommandError {
    let pose = if e.pose_known() {
        ""
    } else {
        " (the arm's pose is now unknown)"
    };
    CommandError::new(ExitCode::Fault, format!("{e}{pose}"))
}

fn get<T: Transport>(
    config: &Config,
    bus: ServoBus<T>,
    json: bool,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    // Connecting already read the angles with GET; nothing else is sent.
    let angles = bus.last_angles().ok_or_else(|| {
        CommandError::new(ExitCode::Fault, "connected, but the angles were not read")
    })?;
    let (q, g) = Gate::from_config(config).map().joints_from_servos(&angles);
    let text = if json {
        format!(
            "{}\n",
            serde_json::json!({ "servo_deg": angles, "joints_deg": q, "gripper_deg": g })
        )
    } else {
        let list = |v: &[f64]| {
            v.iter()
                .map(|a| format!("{a:.1}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        format!(
            "servo (deg):          {}\njoints q1..q5 (deg):  {}\ngripper (deg):        {g:.1}\n",
            list(&angles),
            list(&q)
        )
    };
    write_out(out, &text)?;
    Ok(ExitCode::Ok)
}

fn parse_gripper(config: &Config, text: &str) -> Result<f64, CommandError> {
    match text.trim() {
        "open" => Ok(config.gripper.open_deg),
        "closed" => Ok(config.gripper.closed_deg),
        other => match other.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(CommandError::bad_input(format!(
                "--gripper '{other}': use open, closed or a finite angle in degrees"
            ))),
        },
    }
}

fn set<T: Transport>(
    config: &Config,
    open: impl FnOnce() -> Result<ServoBus<T>, CommandError>,
    args: &SetArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let joints_deg = args.joints.resolve(config.ik.wrist_roll_deg);
    let gripper_deg = args
        .gripper
        .as_deref()
        .map(|g| parse_gripper(config, g))
        .transpose()?;
    let target = Target {
        joints_deg,
        gripper_deg,
    };
    let gate = Gate::from_config(config);
    let refused = |r: crate::servo::Refusal| CommandError::new(ExitCode::Refused, r.to_string());
    // Everything the gate can judge without the pose is judged before the port is even opened.
    gate.check_target(&target).map_err(refused)?;
    let mut bus = open()?;
    let plan = gate.plan(&target, bus.pose().as_ref()).map_err(refused)?;
    let mut run = bus.start_move(&plan).map_err(fault)?;
    let failure = loop {
        match bus.step(&mut run) {
            Ok(Progress::Segment { .. }) => {}
            Ok(Progress::Done | Progress::Stopped) => break None,
            Err(e) => break Some(e),
        }
    };
    let report = run.report();
    let text = match (&failure, args.json) {
        (None, true) => format!(
            "{}\n",
            serde_json::json!({ "sent": report.sent, "completed": report.completed })
        ),
        // A script must learn what was already sent, and whether the pose is still known.
        (Some(e), true) => format!(
            "{}\n",
            serde_json::json!({
                "completed": false,
                "sent": report.sent,
                "error": { "kind": e.kind(), "message": e.to_string() },
                "pose_known": e.pose_known(),
            })
        ),
        // A fault prints no success output; the error on stderr says what was sent.
        (Some(_), false) => String::new(),
        (None, false) => {
            let mut s: String = report.sent.iter().map(|l| format!("sent: {l}\n")).collect();
            s.push_str(&format!(
                "completed: {} ({} segment(s), {} ms of modelled motion; a stop takes effect within {} ms)\n",
                report.completed,
                plan.segments().len(),
                plan.total_ms(),
                plan.worst_stop_latency_ms()
            ));
            s
        }
    };
    write_out(out, &text)?;
    match failure {
        Some(e) => {
            let mut err = fault(e);
            err.message
                .push_str(&format!("; sent before it: {}", report.sent.join(", ")));
            Err(err)
        }
        None if report.completed => Ok(ExitCode::Ok),
        None => Ok(ExitCode::Fault),
    }
}
