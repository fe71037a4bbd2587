//! The built-in simulator: the world (board, cubes, bins), the arm's true error model, grasp
//! physics and the camera renderer. Ground truth here is for tests, reports and the "sim truth"
//! overlay only: the decision path sees the simulated world through the camera and the serial
//! protocol, as it sees the real one.

pub mod arm_model;
pub mod backend;
pub mod bias;
pub mod camera;
pub mod clock;
pub mod firmware;
pub mod grasp;
pub mod paint;
pub mod render;
pub mod rng;
pub mod true_geometry;
pub mod truth;
pub mod world;
