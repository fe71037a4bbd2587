//! `visarm` with no subcommand: the operator console, on the built-in simulator or a real arm.

use crate::config::{Backend, Config};
use crate::exit::{CommandError, ExitCode};
use crate::tui::log_file::LogFile;
use crate::tui::options::{BackendChoice, Options};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, clap::Args)]
pub struct ConsoleArgs {
    /// The simulator's time scale: F wall seconds per simulated second (0.1 runs ten times
    /// faster than real time); the time-scale key changes it while running. With --port only
    /// for a `visarm sim device --pty --time-scale F` (leave it at 1 for a real arm).
    #[arg(long, default_value_t = 1.0, value_name = "F", value_parser = crate::time_scale::parse_live)]
    pub time_scale: f64,
    /// Drive a real arm on this serial port (opening it resets the Uno: the console asks first).
    #[arg(long, value_name = "PATH")]
    pub port: Option<String>,
    /// A real camera (a V4L2 device such as /dev/video4, or its index) or a folder of images
    /// or a recording, instead of the simulated camera: the sort engine's eyes.
    #[arg(long, value_name = "DEVICE|DIR")]
    pub camera: Option<String>,
    /// Where the console writes its log [default: $XDG_STATE_HOME/visarm/console.log, else
    /// ~/.local/state/visarm/console.log, else console.log beside the config].
    #[arg(long, value_name = "PATH")]
    pub log_file: Option<PathBuf>,
    /// Simulator only: the simulated arm's assembly bias, joint=deg (e.g. base=3), instead of
    /// `[sim.arm] bias_deg` (the tuning gauge then shows what to tune).
    #[arg(
        long = "sim-bias",
        allow_hyphen_values = true,
        value_name = "JOINT=DEG,.."
    )]
    pub sim_bias: Option<crate::sim::bias::BiasOverrides>,
}

pub fn run(
    mut config: Config,
    config_path: &Path,
    args: &ConsoleArgs,
) -> Result<ExitCode, CommandError> {
    let log_file = args
        .log_file
        .clone()
        .unwrap_or_else(|| default_log_file(config_path));
    // Before the terminal is looked at: a bad path is bad input wherever the console runs.
    LogFile::check(&log_file).map_err(|e| CommandError::bad_input(e.to_string()))?;
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        return Err(CommandError::bad_input(
            "the console needs a terminal; for scripts use the subcommands (visarm --help)",
        ));
    }
    if let Some(bias) = &args.sim_bias {
        match (&args.port, config.backend, config.sim.as_mut()) {
            (None, Backend::Sim, Some(sim)) => sim.arm.bias_deg = bias.apply(sim.arm.bias_deg),
            _ => {
                return Err(CommandError::bad_input(
                    "--sim-bias is for the built-in simulator (backend = \"sim\" with a [sim] \
                     section, without --port)",
                ));
            }
        }
    }
    let backend = match (&args.port, config.backend) {
        (Some(port), _) => BackendChoice::Serial {
            port: port.clone(),
            time_scale: args.time_scale,
        },
        (None, Backend::Serial) => BackendChoice::Serial {
            port: config.serial.port.clone(),
            time_scale: args.time_scale,
        },
        (None, Backend::Sim) => BackendChoice::Sim {
            time_scale: args.time_scale,
        },
    };
    // The simulated camera's renderer must not print OpenCV's warnings over the screen.
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    crate::tui::run::run(Options {
        config,
        config_path: config_path.to_path_buf(),
        backend,
        camera: args.camera.clone(),
        log_file,
    })
    .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    Ok(ExitCode::Ok)
}

fn default_log_file(config_path: &Path) -> PathBuf {
    let state = std::env::var_os("XDG_STATE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME")
                .filter(|v| !v.is_empty())
                .map(|h| PathBuf::from(h).join(".local/state"))
        });
    match state {
        Some(dir) => dir.join("visarm").join("console.log"),
        None => config_path
            .parent()
            .unwrap_or(Path::new("."))
            .join("console.log"),
    }
}
