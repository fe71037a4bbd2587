//! The servo bus to the original, unmodified Arduino firmware: a sans-I/O codec and request
//! state machine, the firmware's timing model, joint <-> servo mapping, the one safety gate, a
//! transport trait with a serial implementation, and the driver that ties them together. The
//! firmware facts they rely on are in docs/firmware.md.

pub mod bus_error;
pub mod codec;
pub mod dialect;
pub mod driver;
pub mod gate;
pub mod mapping;
pub mod protocol;
pub mod serial;
pub mod timed;
pub mod timing;
pub mod transport;
pub mod worker;

pub use bus_error::{BusError, DeviceFault, HaltReason, ResetEvidence};
pub use codec::{CHANNELS, LineFramer, Reply, ServoDeg, SetCommand};
pub use dialect::{FirmwareId, MoveCommand};
pub use driver::{BusSettings, BusState, MoveReport, MoveRun, Progress, ServoBus, StopHandle};
pub use gate::{Gate, Plan, Refusal, Target};
pub use mapping::ServoMap;
pub use serial::SerialTransport;
pub use timed::TimedLimits;
pub use timing::TimingModel;
pub use transport::{Transport, TransportError};
pub use worker::{BusCommand, BusEvent, BusWorker, MoveId, Synced};
