//! The simulator's one clock. Headless it *jumps*: whoever waits moves it straight to the time
//! waited for, so a run goes as fast as the CPU allows. Live it follows the wall clock, scaled,
//! whether anybody reads the link or not, so the arm settles and the camera's timestamps advance
//! while the bus is idle. The firmware model, the arm physics and the camera all read this clock;
//! only the way time passes differs.

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy)]
enum Mode {
    /// Time moves only when someone waits.
    Jump { now_ms: u64 },
    /// `origin_ms` at `origin`, then `1 / scale` simulated ms per wall ms.
    Wall {
        origin: Instant,
        origin_ms: u64,
        scale: f64,
    },
}

/// A shared handle: clones see the same time.
#[derive(Debug, Clone)]
pub struct SimClock(Arc<Mutex<Mode>>);

impl SimClock {
    /// A clock at 0 that moves only when waited on.
    pub fn jumping() -> SimClock {
        SimClock(Arc::new(Mutex::new(Mode::Jump { now_ms: 0 })))
    }

    /// A clock at 0 that follows the wall clock: `time_scale` wall seconds per simulated second
    /// (1 = real time, 0.1 = ten times faster). A scale that is not a positive finite number
    /// gives a jumping clock.
    pub fn wall(time_scale: f64) -> SimClock {
        let clock = SimClock::jumping();
        clock.set_time_scale(Some(time_scale));
        clock
    }

    fn mode(&self) -> MutexGuard<'_, Mode> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Simulated time now, ms.
    pub fn now_ms(&self) -> u64 {
        now_of(&self.mode())
    }

    /// Wall seconds per simulated second when live; `None` when jumping.
    pub fn time_scale(&self) -> Option<f64> {
        match *self.mode() {
            Mode::Jump { .. } => None,
            Mode::Wall { scale, .. } => Some(scale),
        }
    }

    /// Changes how time passes from now on, without a jump in the time already shown:
    /// `Some(scale)` follows the wall clock, `None` (or a scale that is not a positive finite
    /// number) jumps.
    pub fn set_time_scale(&self, time_scale: Option<f64>) {
        let mut mode = self.mode();
        let now_ms = now_of(&mode);
        *mode = match time_scale.filter(|s| s.is_finite() && *s > 0.0) {
            Some(scale) => Mode::Wall {
                origin: Instant::now(),
                origin_ms: now_ms,
                scale,
            },
            None => Mode::Jump { now_ms },
        };
    }

    /// Lets time pass towards `to_ms`. Jumping, the clock is there at once. Live, this sleeps
    /// at most `max_wall` so that the caller can look at things on the way; call it again until
    /// [`SimClock::now_ms`] reaches `to_ms`.
    pub fn wait_until(&self, to_ms: u64, max_wall: Duration) {
        let sleep = {
            let mut mode = self.mode();
            match &mut *mode {
                Mode::Jump { now_ms } => {
                    *now_ms = (*now_ms).max(to_ms);
                    return;
                }
                Mode::Wall { scale, .. } => {
                    let scale = *scale;
                    let ahead_ms = to_ms.saturating_sub(now_of(&mode));
                    Duration::from_secs_f64(ahead_ms as f64 * scale / 1000.0)
                }
            }
        };
        if !sleep.is_zero() {
            // Never sleep less than a millisecond of wall time: the clock has ms resolution.
            std::thread::sleep(sleep.min(max_wall).max(Duration::from_millis(1)));
        }
    }
}

fn now_of(mode: &Mode) -> u64 {
    match *mode {
        Mode::Jump { now_ms } => now_ms,
        Mode::Wall {
            origin,
            origin_ms,
            scale,
        } => origin_ms + (origin.elapsed().as_secs_f64() * 1000.0 / scale) as u64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jumping_clock_moves_only_when_waited_on_and_never_back() {
        let c = SimClock::jumping();
        assert_eq!(c.now_ms(), 0);
        c.wait_until(2_500, Duration::ZERO);
        assert_eq!(c.now_ms(), 2_500);
        c.wait_until(100, Duration::ZERO);
        assert_eq!(c.now_ms(), 2_500);
        assert_eq!(c.clone().now_ms(), 2_500, "clones share the time");
    }

    #[test]
    fn a_wall_clock_runs_by_itself() {
        // 1 wall ms = 1000 simulated ms: 20 ms of wall time is many simulated seconds.
        let c = SimClock::wall(0.001);
        let before = c.now_ms();
        std::thread::sleep(Duration::from_millis(20));
        assert!(c.now_ms() >= before + 10_000, "{}", c.now_ms());
        assert_eq!(c.time_scale(), Some(0.001));
    }

    #[test]
    fn changing_the_scale_keeps_the_time_shown() {
        let c = SimClock::jumping();
        c.wait_until(5_000, Duration::ZERO);
        c.set_time_scale(Some(1.0));
        assert!(c.now_ms() >= 5_000);
        c.set_time_scale(None);
        let t = c.now_ms();
        std::thread::sleep(Duration::from_millis(5));
        assert_eq!(c.now_ms(), t, "jumping again: frozen until waited on");
        c.set_time_scale(Some(f64::NAN));
        assert_eq!(c.time_scale(), None);
    }
}
