//! `visarm sim device --pty`: a simulated original firmware on a pseudo-terminal.

use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use crate::sim::firmware::{Faults, FirmwareParams, Scenario, serve_pty};
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct DeviceArgs {
    /// Serve on a new pseudo-terminal; its path is the first line of stdout.
    #[arg(long)]
    pub pty: bool,
    /// Device clock against the wall clock: 1 real time, 0.1 ten times faster, 0 instant.
    #[arg(long, default_value_t = 1.0, value_name = "F")]
    pub time_scale: f64,
    /// Faults from the start, comma-separated: silent, reset-during-set, drop-ready, garble, stall.
    #[arg(long, default_value = "", value_name = "LIST")]
    pub faults: String,
    /// A TOML script of timed faults (see tests/scenarios/).
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
}

pub fn run(
    config: &Config,
    args: &DeviceArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    if !args.pty {
        return Err(CommandError::bad_input(
            "give --pty: the simulated device serves on a pseudo-terminal",
        ));
    }
    if !(args.time_scale.is_finite() && args.time_scale >= 0.0) {
        return Err(CommandError::bad_input(format!(
            "--time-scale {} must be a finite number >= 0 (1 = real time, 0 = instant)",
            args.time_scale
        )));
    }
    let faults = Faults::parse_list(&args.faults)
        .map_err(|e| CommandError::bad_input(format!("--faults: {e}")))?;
    let scenario = match &args.script {
        None => Scenario::default(),
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                CommandError::bad_input(format!("cannot read {}: {e}", path.display()))
            })?;
            Scenario::from_toml(&text)
                .map_err(|e| CommandError::bad_input(format!("{}: {e}", path.display())))?
        }
    };
    let params = FirmwareParams::from_config(&config.serial);
    let mut log = std::io::stderr();
    serve_pty(params, faults, scenario, args.time_scale, out, &mut log)
        .map_err(|e| CommandError::new(ExitCode::Fault, e))?;
    Ok(ExitCode::Ok)
}
