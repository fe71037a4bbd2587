//! `visarm sim`: the built-in simulator's own commands.

use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use std::io::Write;

#[derive(Debug, clap::Args)]
pub struct SimArgs {
    #[command(subcommand)]
    pub command: SimCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum SimCommand {
    /// A simulated original firmware on a pseudo-terminal (prints its path first).
    Device(super::sim_device::DeviceArgs),
    /// Render one camera frame of a random scene and its ground truth.
    Render(super::sim_render::RenderArgs),
}

pub fn run(config: &Config, args: &SimArgs, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    match &args.command {
        SimCommand::Device(a) => super::sim_device::run(config, a, out),
        SimCommand::Render(a) => super::sim_render::run(config, a, out),
    }
}
