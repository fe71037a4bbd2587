//! The built-in simulator.

pub mod firmware;
