//! The command line: one file per subcommand, each a thin shell around the library.

mod answer;
mod arm;
mod arm_failure;
mod bench;
mod calibrate;
mod calibrate_arm;
pub mod calibrate_arm_report;
mod console;
mod detect;
mod fk;
mod ik;
mod register;
mod replay;
mod sim;
mod sim_device;
mod sim_render;
mod sort;
mod sort_drive;
mod sort_rig;
pub mod values;

pub use answer::usage_answer;

use crate::config::{self, Config};
use crate::exit::{CommandError, ExitCode};
use clap::{Parser, Subcommand};
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "visarm",
    version,
    about = "Operator console for the Visarm colour-sorting robot arm",
    long_about = "Operator console for the Visarm colour-sorting robot arm.\n\nWithout a \
                  subcommand, opens the interactive console (on the built-in simulator unless \
                  --port or backend = \"serial\"); press ? in it for the keys."
)]
pub struct Cli {
    /// Rig description to use [default: $VISARM_CONFIG, else ./config/visarm.toml, else
    /// $XDG_CONFIG_HOME/visarm/visarm.toml (~/.config when unset)].
    #[arg(long, global = true, value_name = "PATH")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub console: console::ConsoleArgs,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Forward kinematics: where the tool point is for given joint angles.
    Fk(fk::FkArgs),
    /// Inverse kinematics: every candidate for a target, and the one chosen.
    Ik(ik::IkArgs),
    /// One-shot commands to the arm through the servo driver and the safety gate.
    Arm(arm::ArmArgs),
    /// The built-in simulator: a simulated firmware device, rendered frames.
    Sim(sim::SimArgs),
    /// Find the board and the cubes in one photo of the survey view.
    Detect(detect::DetectArgs),
    /// Empty-board registration at the survey pose (simulator, or --image): exit 6 if not found.
    Register(register::RegisterArgs),
    /// Camera intrinsics from chessboard photos (optionally written to the config).
    Calibrate(calibrate::CalibrateArgs),
    /// The arm measures its own joint offsets from board views (optionally written).
    CalibrateArm(calibrate_arm::CalibrateArmArgs),
    /// A whole sort run: headless on the simulator, with a report.
    Sort(sort::SortArgs),
    /// Play a recorded session through today's pipeline.
    Replay(replay::ReplayArgs),
    /// Benchmarks that compare against a baseline in the same run.
    Bench(bench::BenchArgs),
}

/// Runs a parsed command line, writing its normal output to `out`. A `--json` command that
/// fails answers on stdout too (see [`answer`]).
pub fn run(cli: Cli, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    let json = cli.command.as_ref().is_some_and(Command::wants_json);
    let mut out = answer::Tracked::new(out);
    let result = dispatch(cli, &mut out);
    if json {
        answer::on_failure(&result, &mut out)?;
    }
    result
}

impl Command {
    /// Whether the command was asked for JSON.
    fn wants_json(&self) -> bool {
        match self {
            Command::Fk(a) => a.json,
            Command::Ik(a) => a.json,
            Command::Arm(a) => a.wants_json(),
            Command::Sim(_) => false,
            Command::Detect(a) => a.json,
            Command::Register(a) => a.json,
            Command::Calibrate(a) => a.json,
            Command::CalibrateArm(a) => a.json,
            Command::Sort(a) => a.json,
            Command::Replay(a) => a.json,
            Command::Bench(a) => match &a.what {
                bench::BenchWhat::Vision(v) => v.json,
            },
        }
    }
}

fn dispatch(cli: Cli, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    let load = || {
        let path = config::find(cli.config.as_deref())?;
        Config::load(&path).map_err(CommandError::from)
    };
    match &cli.command {
        None => {
            let path = config::find(cli.config.as_deref())?;
            console::run(Config::load(&path)?, &path, &cli.console)
        }
        Some(Command::Fk(args)) => fk::run(&load()?, args, out),
        Some(Command::Ik(args)) => ik::run(&load()?, args, out),
        Some(Command::Arm(args)) => arm::run(&load()?, args, out),
        Some(Command::Sim(args)) => sim::run(&load()?, args, out),
        Some(Command::Detect(args)) => detect::run(&load()?, args, out),
        Some(Command::Register(args)) => register::run(&load()?, args, out),
        Some(Command::Sort(args)) => match &args.port {
            // `--port`: the same run on a real arm.
            Some(port) => sort_rig::run(&load()?, args, port, out),
            None => sort::run(&load()?, args, out),
        },
        // A recording carries the config it ran with.
        Some(Command::Replay(args)) => replay::run(args, out),
        Some(Command::Calibrate(args)) => {
            let path = config::find(cli.config.as_deref())?;
            let config = Config::load(&path).map_err(CommandError::from)?;
            calibrate::run(&config, &path, args, out)
        }
        Some(Command::CalibrateArm(args)) => {
            let path = config::find(cli.config.as_deref())?;
            let config = Config::load(&path).map_err(CommandError::from)?;
            calibrate_arm::run(&config, &path, args, out)
        }
        Some(Command::Bench(args)) => bench::run(&load()?, args, out),
    }
}

pub(crate) fn write_out(out: &mut dyn Write, text: &str) -> Result<(), CommandError> {
    out.write_all(text.as_bytes())
        .map_err(|e| CommandError::new(ExitCode::Fault, format!("cannot write the output: {e}")))
}
