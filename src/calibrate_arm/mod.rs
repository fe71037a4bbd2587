//! `visarm calibrate-arm`'s pure core: the arm model seen through the wrist camera
//! (`model`), the choice of view poses (`views`), the Levenberg–Marquardt identification with
//! standard deviations, observability and left-out parameters (`solve`), the judgement of a
//! fit (`judge`: held-out views, limits), and the console's tuning gauge (`gauge`: one
//! registration against the model, and the joint it points at). The moves, frames and
//! registrations are at the edge, in `cli/calibrate_arm.rs`.

mod gauge;
mod judge;
mod model;
mod prior;
mod setup;
mod solve;
mod views;

pub use gauge::{Gauge, GaugeReading, JointLean};
pub use judge::{Judged, Limits, judge};
pub use model::{ArmModelFixed, ArmParams, Param, View};
pub use setup::{nominal, nominal_params, params_to_estimate, view_settings};
pub use solve::{Estimate, Fit, FitSettings, Unobservable, fit, observability, residuals, rms};
pub use views::{ViewPose, ViewSettings, candidates, choose, next_view};

#[cfg(test)]
mod solve_tests;
