//! The operator console: a ratatui + crossterm TUI over the servo bus and the simulator.
//!
//! - [`state::App`] holds everything shown; [`update::update`] changes it for one event and
//!   returns [`event::Effect`]s, without I/O.
//! - [`ui::render`] draws it, one file per panel under [`panels`].
//! - [`run`] wires the console up from its [`options`] and takes it down; `event_loop` owns
//!   the terminal: keys, signals, the bus, the simulator's truth and the camera feed one
//!   `select!`; it redraws only after a change, at most `console.max_fps` times a second, in
//!   synchronized updates, and hands `update`'s effects to `effects` (`connect` opens a real
//!   arm, [`save_diff`] shows what a save would change).
//!   [`threads`] feeds it keys, signals and other threads' panics; [`watch`] turns the clock
//!   tick into truth and camera-rate events; [`log_layer`] turns every thread's `tracing`
//!   events into log lines; [`log_file`] keeps the log off the screen.
//! - [`console_run`] attaches the sort engine wherever there is a camera; [`sort_thread`] runs
//!   it, its vision and the session recording beside the bus thread, off the UI thread.
//! - [`recording`] writes a session (the record key) that `visarm replay` reads.

pub mod action;
mod calibrate;
pub mod calibration;
pub mod calibration_run;
mod connect;
mod console;
pub mod console_run;
mod effects;
pub mod engine;
pub mod error;
pub mod event;
mod event_loop;
pub mod gauge;
pub mod keymap;
pub mod live_detect;
pub mod log;
pub mod log_file;
pub mod log_layer;
pub mod options;
pub mod panels;
pub mod recording;
pub mod run;
pub mod save_diff;
pub mod signals;
pub mod sort_thread;
pub mod state;
pub mod theme;
pub mod threads;
pub mod ui;
pub mod update;
pub mod watch;

pub use event::{Effect, Event};
pub use state::App;
pub use update::update;

#[cfg(test)]
mod calibrate_tests;
#[cfg(test)]
mod update_tests;
