//! The vision: frames in, measurements out (no device, no screen). Board registration at every
//! survey (tolerant of cubes covering corners), colour detection with parallax-correct
//! robot-frame positions, the grasp check, camera calibration, and the original's pipeline as
//! a benchmark baseline.

pub mod align;
pub mod baseline;
pub mod calibrate;
pub mod clahe;
pub mod color;
pub mod cubes;
pub mod geometry;
pub mod grasp;
pub mod gray;
pub mod jaw_outline;
pub mod jaw_tips;
pub mod jaw_view;
pub mod markers;
pub mod masks;
pub mod parallel;
pub mod pipeline;
pub mod region_labels;
pub mod register;
pub mod subpix;
pub mod survey;
pub mod visible_area;

pub use cubes::Detection;
pub use pipeline::{FrameReport, VisionPipeline};

/// What can go wrong inside the vision code.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    #[error("frame: {0}")]
    Frame(String),
    #[error("detection worker: {0}")]
    Worker(String),
}
