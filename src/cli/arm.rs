//! `visarm arm`: one-shot commands to a real (or simulated) arm through the servo driver and
//! the safety gate.

use super::arm_failure::ArmFailure;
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
    /// Read the angles: {"servo_deg":[6],"joints_deg":[5],"gripper_deg":g,"firmware":".."} with
    /// --json (`original`, or `visarm <version>` when the `HELLO` on connect found ours).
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

impl ArmArgs {
    pub(super) fn wants_json(&self) -> bool {
        match &self.command {
            ArmCommand::Get { json } => *json,
            ArmCommand::Set(s) => s.json,
        }
    }
}

pub fn run(config: &Config, args: &ArmArgs, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    let settings = BusSettings::from_config(config).with_time_scale(args.time_scale.factor());
    // An explicit port is always the serial line; without one the config's backend decides.
    let link = match (&args.port, config.backend) {
        (Some(port), _) => ArmTarget::Serial(port.clone()),
        (None, Backend::Serial) => ArmTarget::Serial(config.serial.port.clone()),
        (None, Backend::Sim) => ArmTarget::Sim,
    };
    match link {
        ArmTarget::Serial(port) => {
            let open = || {
                let t =
                    SerialTransport::from_config(&port, &config.serial).map_err(BusError::from)?;
                Ok(ServoBus::open(t, settings)?)
            };
            command(config, args, open, out)
        }
        ArmTarget::Sim => {
            let open = || {
                let sim = config.sim.as_ref().ok_or_else(|| {
                    ArmFailure::Input(CommandError::bad_input(
                        "backend = \"sim\" needs a [sim] section in the config, or give --port",
                    ))
                })?;
                let rig = SimRig::new(config, &SimOptions::from_sim(sim))
                    .map_err(|e| ArmFailure::Input(CommandError::bad_input(e.to_string())))?;
                Ok(ServoBus::open(rig, BusSettings::from_config(config))?)
            };
            command(config, args, open, out)
        }
    }
}

/// Where the one-shot command goes.
enum ArmTarget {
    Serial(String),
    /// The built-in simulator, in-process: a fresh rig each call, on a simulated clock.
    Sim,
}

fn command<T: Transport>(
    config: &Config,
    args: &ArmArgs,
    open: impl FnOnce() -> Result<ServoBus<T>, ArmFailure>,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let (json, result) = match &args.command {
        ArmCommand::Get { json } => (*json, get(config, open, *json)),
        ArmCommand::Set(set_args) => (set_args.json, set(config, open, set_args)),
    };
    match result {
        Ok((text, code)) => {
            write_out(out, &text)?;
            Ok(code)
        }
        Err((failure, sent)) => {
            // A script must learn what was already sent, and whether the pose is still known;
            // the text output prints nothing, the error on stderr says it all.
            if json {
                write_out(out, &format!("{}\n", failure.answer(&sent)))?;
            }
            Err(failure.into_command_error(&sent))
        }
    }
}

/// What a command printed and its exit code, or why it failed and the `SET`s sent before.
type Answer = Result<(String, ExitCode), (ArmFailure, Vec<String>)>;

fn get<T: Transport>(
    config: &Config,
    open: impl FnOnce() -> Result<ServoBus<T>, ArmFailure>,
    json: bool,
) -> Answer {
    let bus = open().map_err(|f| (f, Vec::new()))?;
    // Connecting already read the angles with GET; nothing else is sent.
    let angles = bus.last_angles().ok_or_else(|| {
        let e = CommandError::new(ExitCode::Fault, "connected, but the angles were not read");
        (ArmFailure::Input(e), Vec::new())
    })?;
    let (q, g) = Gate::from_config(config).map().joints_from_servos(&angles);
    let text = if json {
        format!(
            "{}\n",
            serde_json::json!({
                "servo_deg": angles,
                "joints_deg": q,
                "gripper_deg": g,
                "firmware": bus.firmware().to_string(),
            })
        )
    } else {
        let list = |v: &[f64]| {
            v.iter()
                .map(|a| format!("{a:.1}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        format!(
            "servo (deg):          {}\njoints q1..q5 (deg):  {}\ngripper (deg):        {g:.1}\nfirmware:             {}\n",
            list(&angles),
            list(&q),
            bus.firmware()
        )
    };
    Ok((text, ExitCode::Ok))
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
    open: impl FnOnce() -> Result<ServoBus<T>, ArmFailure>,
    args: &SetArgs,
) -> Answer {
    let nothing_sent = |f: ArmFailure| (f, Vec::new());
    let joints_deg = args.joints.resolve(config.ik.wrist_roll_deg);
    let gripper_deg = args
        .gripper
        .as_deref()
        .map(|g| parse_gripper(config, g))
        .transpose()
        .map_err(|e| nothing_sent(ArmFailure::Input(e)))?;
    let target = Target {
        joints_deg,
        gripper_deg,
    };
    let gate = Gate::from_config(config);
    // Everything the gate can judge without the pose is judged before the port is even opened.
    gate.check_target(&target)
        .map_err(|r| nothing_sent(r.into()))?;
    let mut bus = open().map_err(nothing_sent)?;
    let plan = gate
        .plan(&target, bus.pose().as_ref())
        .map_err(|r| nothing_sent(r.into()))?;
    let mut run = bus.start_move(&plan).map_err(|e| nothing_sent(e.into()))?;
    let failure = loop {
        match bus.step(&mut run) {
            Ok(Progress::Segment { .. }) => {}
            Ok(Progress::Done | Progress::Stopped) => break None,
            Err(e) => break Some(e),
        }
    };
    let report = run.report();
    if let Some(e) = failure {
        return Err((e.into(), report.sent.clone()));
    }
    let text = if args.json {
        format!(
            "{}\n",
            serde_json::json!({ "sent": report.sent, "completed": report.completed })
        )
    } else {
        let mut s: String = report.sent.iter().map(|l| format!("sent: {l}\n")).collect();
        if bus.firmware().is_visarm() {
            s.push_str(&format!(
                "completed: {} (one timed MOVE of {} ms or more on {}; a stop halts it within a frame)\n",
                report.completed,
                plan.timed().ms(),
                bus.firmware()
            ));
            return Ok((s, exit_code(report.completed)));
        }
        s.push_str(&format!(
            "completed: {} ({} segment(s), {} ms of modelled motion; a stop takes effect within {} ms)\n",
            report.completed,
            plan.segments().len(),
            plan.total_ms(),
            plan.worst_stop_latency_ms()
        ));
        s
    };
    Ok((text, exit_code(report.completed)))
}

fn exit_code(completed: bool) -> ExitCode {
    if completed {
        ExitCode::Ok
    } else {
        ExitCode::Fault
    }
}
