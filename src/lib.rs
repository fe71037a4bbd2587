//! Visarm: operator console for a low-cost, vision-guided, colour-sorting robot arm.
//!
//! The library holds every pure core (config, kinematics, protocol, simulator) so that the
//! console, the one-shot CLI commands and the tests all drive the same code.

pub mod calibrate_arm;
pub mod camera;
pub mod cli;
pub mod config;
pub mod exit;
pub mod files;
pub mod firmware_limit;
pub mod joint;
pub mod kinematics;
pub mod number_text;
pub mod record;
pub mod report;
pub mod servo;
pub mod sim;
pub mod sort;
pub mod time_scale;
pub mod tui;
pub mod vision;
pub mod workspace;
