//! A pure, time-driven model of the original, unmodified Arduino firmware on its Uno (and of
//! ours, `[sim] firmware = "visarm"`, docs/visarm-firmware.md), faithful
//! to its observed behaviour byte for byte and to the board's serial timing (docs/firmware.md),
//! with injectable faults; and [`SimLink`], an in-process [`crate::servo::Transport`] over it on a simulated
//! clock. The pty device (`visarm sim device --pty`) runs the same model on the wall clock.

mod faults;
pub(crate) mod link;
mod model;
mod pty;
mod scan;

pub use faults::{Fault, Faults, Scenario, ScenarioEvent, ScriptError, Trigger, UnknownFault};
pub use link::{FirmwareProbe, SimLink};
pub use model::{DeviceEvent, Firmware, FirmwareParams, VisarmParams};
pub use pty::{PtyError, describe, serve_pty};
pub use scan::scan_set;
