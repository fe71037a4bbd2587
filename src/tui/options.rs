//! What the console is asked to open: the config, the backend (the simulator or a real arm's
//! port), a camera instead of the simulated one, and the log file.

use crate::config::Config;
use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq)]
pub enum BackendChoice {
    Sim {
        time_scale: f64,
    },
    /// A real arm (or a `visarm sim device --pty` running at `time_scale`).
    Serial {
        port: String,
        time_scale: f64,
    },
}

pub struct Options {
    pub config: Config,
    pub config_path: PathBuf,
    pub backend: BackendChoice,
    /// `--camera DEVICE|DIR`: a real camera or a folder/recording instead of the simulated one.
    pub camera: Option<String>,
    pub log_file: PathBuf,
}
