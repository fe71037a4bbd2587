//! The original firmware's timing model, as pure functions: one `SET` moves the channels one after
//! another, 0 to 5, in 1-degree steps of `step_ms` each from the current angle to the target
//! inclusive, so it lasts Σ over the six channels of (|Δ| + 1) · step_ms. The firmware clamps
//! every target to ±limit first, so the model does too.

use super::codec::ServoDeg;

/// Steps (each `step_ms` long) that one `SET` from `from` to `to` takes.
pub fn set_steps(from: &ServoDeg, to: &ServoDeg, limit_deg: i32) -> u64 {
    from.iter()
        .zip(to)
        .map(|(from, to)| {
            let target = (*to).clamp(-limit_deg, limit_deg);
            u64::from(target.abs_diff(*from)) + 1
        })
        .sum()
}

/// The firmware's timing, and the host's allowances around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingModel {
    /// One 1-degree step of one channel, ms (the firmware's delay).
    pub step_ms: u64,
    /// Added to every modelled reply time before it counts as a time-out, ms.
    pub margin_ms: u64,
    /// A `READY` sooner than this fraction of the modelled motion is suspect.
    pub early_ready_ratio: f64,
    /// How fast the device's clock runs against the host's: 1 for real hardware, the simulated
    /// device's `--time-scale` otherwise (0.05 = twenty times faster, 0 = instant).
    pub time_scale: f64,
}

impl TimingModel {
    pub fn from_config(serial: &crate::config::Serial) -> Self {
        TimingModel {
            step_ms: serial.step_ms,
            margin_ms: serial.reply_margin_ms,
            early_ready_ratio: serial.early_ready_ratio,
            time_scale: 1.0,
        }
    }

    pub fn with_time_scale(mut self, time_scale: f64) -> Self {
        self.time_scale = time_scale;
        self
    }

    /// Modelled motion of one `SET` on the device's own clock, ms.
    pub fn set_motion_ms(&self, from: &ServoDeg, to: &ServoDeg, limit_deg: i32) -> u64 {
        set_steps(from, to, limit_deg) * self.step_ms
    }

    /// The same on the host's clock, ms.
    pub fn host_ms(&self, device_ms: u64) -> u64 {
        (device_ms as f64 * self.time_scale).ceil() as u64
    }

    /// How long after writing a `SET` its `READY` may take before it is a time-out, host ms.
    pub fn set_deadline_ms(&self, motion_ms: u64) -> u64 {
        self.host_ms(motion_ms) + self.margin_ms
    }

    /// A `READY` sooner than this after writing the `SET` cannot be the end of its motion, host ms.
    pub fn earliest_ready_ms(&self, motion_ms: u64) -> u64 {
        (self.host_ms(motion_ms) as f64 * self.early_ready_ratio).floor() as u64
    }

    /// Deadline for a reply that involves no motion (`GET`, a refused `SET`), host ms.
    pub fn reply_deadline_ms(&self) -> u64 {
        self.margin_ms
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> TimingModel {
        TimingModel {
            step_ms: 49,
            margin_ms: 1500,
            early_ready_ratio: 0.5,
            time_scale: 1.0,
        }
    }

    #[test]
    fn unchanged_channels_still_cost_one_step_each() {
        assert_eq!(set_steps(&[0; 6], &[0; 6], 90), 6);
        assert_eq!(model().set_motion_ms(&[0; 6], &[0; 6], 90), 294);
    }

    #[test]
    fn reference_transcript_durations() {
        // SET 10 0 0 0 0 0 from boot: 11 + 5 steps.
        assert_eq!(
            model().set_motion_ms(&[0; 6], &[10, 0, 0, 0, 0, 0], 90),
            16 * 49
        );
        // SET 200 -200 0 0 0 0 after it: clamped to 90/-90: 81 + 91 + 4 steps = 8624 ms (~8.7 s).
        let ms = model().set_motion_ms(&[10, 0, 0, 0, 0, 0], &[200, -200, 0, 0, 0, 0], 90);
        assert_eq!(ms, 176 * 49);
        assert_eq!(ms, 8624);
    }

    #[test]
    fn deadlines_cover_the_motion_plus_margin_and_scale() {
        let m = model();
        assert_eq!(m.set_deadline_ms(8624), 8624 + 1500);
        assert_eq!(m.earliest_ready_ms(8624), 4312);
        let fast = m.with_time_scale(0.05);
        assert_eq!(fast.set_deadline_ms(8624), 432 + 1500);
        assert_eq!(fast.earliest_ready_ms(8624), 216);
        let instant = m.with_time_scale(0.0);
        assert_eq!(instant.set_deadline_ms(8624), 1500);
        assert_eq!(instant.earliest_ready_ms(8624), 0);
    }
}
