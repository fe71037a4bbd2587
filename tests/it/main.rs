//! The integration tests, one binary: each file is a module, so the suite links OpenCV once
//! instead of once per file. cargo-nextest still runs every test in its own process, which the
//! pseudo-terminal tests need (`TTYPort::pair` is not thread-safe).

mod common;
mod support;

mod cli_kinematics;
mod config_invalid;
mod config_writeback;
mod kinematics;
mod servo_arm;
mod servo_config;
mod servo_driver_pty;
mod servo_pty;
mod sim_arm;
mod sim_backend;
mod sim_config;
mod sim_grasp;
mod sim_mount;
mod sim_render;
mod sim_render_cli;
mod sim_source;
mod sim_world;
mod vision_calibrate;
mod vision_cli;
mod vision_detect;
mod vision_grasp;
mod vision_sources;
