//! Why the console could not start or had to stop: each cause with what failed.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ConsoleError {
    #[error("cannot open the log file {path}: {source}")]
    LogFile {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot start the simulator: {0}")]
    Sim(#[from] crate::sim::backend::SimError),
    #[error("cannot start the simulated camera: {0}")]
    SimCamera(#[from] crate::sim::render::RenderError),
    #[error("cannot start the servo bus thread: {0}")]
    Bus(std::io::Error),
    #[error("cannot start a console thread: {0}")]
    Thread(std::io::Error),
    #[error("cannot listen for signals: {0}")]
    Signals(std::io::Error),
    #[error("terminal: {0}")]
    Terminal(std::io::Error),
    #[error("cannot open the camera {spec}: {source}")]
    Camera {
        spec: String,
        source: crate::camera::CameraError,
    },
}
