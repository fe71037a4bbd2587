//! `visarm calibrate-arm`'s pure core: the arm model seen through the wrist camera
//! (`model`), the choice of view poses (`views`), the Levenberg–Marquardt identification with
//! standard deviations, observability and left-out parameters (`solve`), the judgement of a
//! fit (`judge`: held-out views, limits), and the console's tuning gauge (`gauge`: one
//! registration against the model, and the joint it points at). The steps themselves are a
//! state machine (`session`: move to a view, wait, look) that the CLI and the console both
//! drive; what the measurements come to is `outcome` (the fit, its judgement, the config
//! edits). The one file here with I/O is `look` (a frame's registration, OpenCV); the moves
//! are at the edges, `cli/calibrate_arm.rs` and `tui/calibration_run.rs`.

mod gauge;
mod judge;
mod look;
mod model;
mod outcome;
mod prior;
mod session;
mod setup;
mod solve;
mod survey_pose;
mod tool_sigma;
mod views;
mod whiten;

pub use gauge::{Gauge, GaugeReading, JointLean};
pub use judge::{Judged, Limits, judge};
pub use look::Looker;
pub use model::{ArmModelFixed, ArmParams, Finger, JawPoint, Param, View};
pub use outcome::{Measured, Outcome, edits, outcome, with_fit};
pub use session::{Action, Failure, Look, Reply, Session, ViewRecord};
pub use setup::{nominal, nominal_params, params_to_estimate, view_settings};
pub use solve::{
    Estimate, Fit, FitSettings, Unobservable, board_residuals, fit, jaw_rms, observability,
    residuals, rms,
};
pub use survey_pose::{SurveyMove, reachable_survey};
pub use tool_sigma::{ToolSigma, tool_sigma};
pub use views::{ViewPose, ViewSettings, candidates, choose, next_view};

#[cfg(test)]
mod gls_tests;
#[cfg(test)]
mod solve_tests;
