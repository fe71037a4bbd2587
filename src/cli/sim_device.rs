//! Owned by the servo-bus work; a placeholder until it lands.

use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use std::io::Write;

#[derive(Debug, clap::Args)]
pub struct DeviceArgs {}

pub fn run(
    _config: &Config,
    _args: &DeviceArgs,
    _out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    Err(CommandError::bad_input(
        "this command is not available in this build yet",
    ))
}
