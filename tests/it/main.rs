//! The integration tests, one binary: each file is a module, so the suite links OpenCV once
//! instead of once per file. cargo-nextest still runs every test in its own process, which the
//! pseudo-terminal tests need (`TTYPort::pair` is not thread-safe).
//!
//! Every module is `#[cfg(test)]` (always true in a test binary) so that clippy treats the
//! helpers as test code too: the lint policy allows unwrap, expect, panic and indexing in tests.

#[cfg(test)]
mod calibrate_arm_cli;
#[cfg(test)]
mod console_calibrate;
#[cfg(test)]
mod hostile;
#[cfg(test)]
mod perfect_eyes;
#[cfg(test)]
mod support;

#[cfg(test)]
mod camera_feed;
#[cfg(test)]
mod cli_bounds;
#[cfg(test)]
mod cli_json_failures;
#[cfg(test)]
mod cli_kinematics;
#[cfg(test)]
mod cli_values;
#[cfg(test)]
mod config_files;
#[cfg(test)]
mod config_invalid;
#[cfg(test)]
mod config_save_links;
#[cfg(test)]
mod config_writeback;
#[cfg(test)]
mod console_e2e;
#[cfg(test)]
mod console_frame_demand;
#[cfg(test)]
mod console_gauge;
#[cfg(test)]
mod console_live;
#[cfg(test)]
mod console_panels;
#[cfg(test)]
mod console_panels_fit;
#[cfg(test)]
mod console_signals;
#[cfg(test)]
mod console_tracing;
#[cfg(test)]
mod firmware_avr;
#[cfg(test)]
mod guarded_inputs;
#[cfg(test)]
mod ik_boundaries;
#[cfg(test)]
mod image_headers;
#[cfg(test)]
mod kinematics;
#[cfg(test)]
mod record_links;
#[cfg(test)]
mod record_replay;
#[cfg(test)]
mod record_retell;
#[cfg(test)]
mod record_shipped;
#[cfg(test)]
mod render_links;
#[cfg(test)]
mod servo_arm;
#[cfg(test)]
mod servo_config;
#[cfg(test)]
mod servo_driver_pty;
#[cfg(test)]
mod servo_hupcl;
#[cfg(test)]
mod servo_pty;
#[cfg(test)]
mod servo_stale_input;
#[cfg(test)]
mod servo_visarm;
#[cfg(test)]
mod servo_worker;
#[cfg(test)]
mod sim_arm;
#[cfg(test)]
mod sim_audit_colors;
#[cfg(test)]
mod sim_audit_truth;
#[cfg(test)]
mod sim_backend;
#[cfg(test)]
mod sim_clock;
#[cfg(test)]
mod sim_config;
#[cfg(test)]
mod sim_grasp;
#[cfg(test)]
mod sim_mount;
#[cfg(test)]
mod sim_render;
#[cfg(test)]
mod sim_render_cli;
#[cfg(test)]
mod sim_source;
#[cfg(test)]
mod sim_world;
#[cfg(test)]
mod sort_cli;
#[cfg(test)]
mod sort_engine_align;
#[cfg(test)]
mod sort_engine_script;
#[cfg(test)]
mod sort_engine_sim;
#[cfg(test)]
mod sort_failure_causes;
#[cfg(test)]
mod sort_live;
#[cfg(test)]
mod sort_plan;
#[cfg(test)]
mod sort_report_numbers;
#[cfg(test)]
mod sort_resume;
#[cfg(test)]
mod sort_stop;
#[cfg(test)]
mod sort_visual_servo;
#[cfg(test)]
mod vision_align;
#[cfg(test)]
mod vision_board_pose;
#[cfg(test)]
mod vision_calibrate;
#[cfg(test)]
mod vision_cli;
#[cfg(test)]
mod vision_detect;
#[cfg(test)]
mod vision_detect_equal;
#[cfg(test)]
mod vision_eq16;
#[cfg(test)]
mod vision_fine_first;
#[cfg(test)]
mod vision_grasp;
#[cfg(test)]
mod vision_hidden;
#[cfg(test)]
mod vision_photos;
#[cfg(test)]
mod vision_register;
#[cfg(test)]
mod vision_sources;
#[cfg(test)]
mod vision_subpix;
