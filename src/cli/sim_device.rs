//! `visarm sim device --pty [--firmware original|visarm]`: a simulated firmware (the original,
//! or ours) on a pseudo-terminal.

use super::values::TimeScale;
use crate::config::{Config, SimFirmware};
use crate::exit::{CommandError, ExitCode};
use crate::files::{Guard, read_text};
use crate::sim::firmware::{Fault, Faults, FirmwareParams, Scenario, serve_pty};
use std::io::Write;
use std::path::PathBuf;

/// `--script`: a few timed faults in TOML (the ones in tests/scenarios/ are under 1 KB).
const SCRIPT: Guard = Guard {
    wanted: "a fault script in TOML (see tests/scenarios/)",
    limit_bytes: 256 * 1024,
};

#[derive(Debug, clap::Args)]
pub struct DeviceArgs {
    /// Serve on a new pseudo-terminal; its path is the first line of stdout.
    #[arg(long)]
    pub pty: bool,
    /// Device clock against the wall clock: 1 real time, 0.1 ten times faster, 0 instant (the
    /// clock jumps to the next event: nothing waits).
    #[arg(long, default_value_t = TimeScale::REAL_TIME, allow_hyphen_values = true, value_name = "F")]
    pub time_scale: TimeScale,
    /// Faults from the start, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "LIST")]
    pub faults: Vec<Fault>,
    /// A TOML script of timed faults (see tests/scenarios/).
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
    /// Which firmware the device runs: the original sketch, or ours (docs/visarm-firmware.md).
    /// Default: `[sim] firmware` of the config, or the original without a `[sim]` section.
    #[arg(long, value_enum, value_name = "NAME")]
    pub firmware: Option<FirmwareArg>,
}

/// `--firmware`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FirmwareArg {
    Original,
    Visarm,
}

impl From<FirmwareArg> for SimFirmware {
    fn from(f: FirmwareArg) -> SimFirmware {
        match f {
            FirmwareArg::Original => SimFirmware::Original,
            FirmwareArg::Visarm => SimFirmware::Visarm,
        }
    }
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
    let faults = args
        .faults
        .iter()
        .fold(Faults::none(), |faults, fault| faults.with(*fault));
    let scenario = match &args.script {
        None => Scenario::default(),
        Some(path) => {
            let text = read_text(path, SCRIPT)
                .map_err(|e| CommandError::bad_input(e.to_string()).with_source(e))?;
            Scenario::from_toml(&text).map_err(|e| {
                CommandError::bad_input(format!("{}: {e}", path.display())).with_source(e)
            })?
        }
    };
    let kind = args.firmware.map(SimFirmware::from).unwrap_or_else(|| {
        config
            .sim
            .as_ref()
            .map_or(SimFirmware::Original, |s| s.firmware)
    });
    let params = FirmwareParams::for_firmware(&config.serial, kind, &config.firmware);
    let mut log = std::io::stderr();
    serve_pty(params, faults, scenario, args.time_scale, out, &mut log)
        .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()).with_source(e))?;
    Ok(ExitCode::Ok)
}
