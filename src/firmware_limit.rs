//! The original firmware's servo range: the one fact about the firmware that config validation,
//! the servo bus and the simulator all rely on, kept in a leaf so none of them imports another
//! for it.

/// The firmware's servo range, ±deg: it clamps every channel to it silently (docs/firmware.md),
/// so nothing beyond it may be sent and config limits must lie within it.
pub const FIRMWARE_LIMIT_DEG: i32 = 90;
