//! `visarm arm`: one-shot commands to a real (or simulated) arm through the servo driver.
//! Owned by the servo-bus work; a placeholder until it lands.

use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use std::io::Write;

#[derive(Debug, clap::Args)]
pub struct ArmArgs {}

pub fn run(
    _config: &Config,
    _args: &ArmArgs,
    _out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    Err(CommandError::bad_input(
        "`visarm arm` is not available in this build yet",
    ))
}
