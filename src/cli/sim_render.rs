//! Owned by the simulator work; a placeholder until it lands.

use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use std::io::Write;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {}

pub fn run(
    _config: &Config,
    _args: &RenderArgs,
    _out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    Err(CommandError::bad_input(
        "this command is not available in this build yet",
    ))
}
