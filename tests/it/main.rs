//! The integration tests, one binary: each file is a module, so the suite links OpenCV once
//! instead of once per file. cargo-nextest still runs every test in its own process, which the
//! pseudo-terminal tests need (`TTYPort::pair` is not thread-safe).

mod common;
mod support;

mod cli_kinematics;
mod cli_values;
mod config_files;
mod config_invalid;
mod config_writeback;
mod console_e2e;
mod console_panels;
mod ik_boundaries;
mod kinematics;
mod record_replay;
mod servo_arm;
mod servo_config;
mod servo_driver_pty;
mod servo_hupcl;
mod servo_pty;
mod servo_stale_input;
mod servo_worker;
mod sim_arm;
mod sim_backend;
mod sim_clock;
mod sim_config;
mod sim_grasp;
mod sim_mount;
mod sim_render;
mod sim_render_cli;
mod sim_source;
mod sim_world;
mod sort_engine_sim;
