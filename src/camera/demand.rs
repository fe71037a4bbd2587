//! "A frame now, please": a look that waits for a frame asks its camera thread, which then
//! takes one at once instead of at its next period. A console paces its camera at a couple of
//! frames per second to spare the CPU, and without this every look waited up to a period for
//! a frame: on the simulator at `--time-scale 0.1` that was 5 s of arm time per frame.
//!
//! Asking is cheap and idempotent: one ask stands until the producer takes it.

use super::newest::Running;
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, bounded};
use std::time::{Duration, Instant};

/// Longest wait of a producer between looks at its stop flag.
const STOP_POLL: Duration = Duration::from_millis(20);

/// The consumer's side: asks for a frame now.
#[derive(Debug, Clone)]
pub struct FrameDemand(Sender<()>);

/// The producer's side: waits for its period or an ask, whichever comes first.
#[derive(Debug)]
pub struct DemandWait(Receiver<()>);

/// How a producer's wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// Its period came round.
    Due,
    /// A consumer asked for a frame now.
    Asked,
    /// The thread is to stop.
    Stopped,
}

/// A demand and the wait it ends.
pub fn frame_demand() -> (FrameDemand, DemandWait) {
    let (tx, rx) = bounded(1);
    (FrameDemand(tx), DemandWait(rx))
}

impl FrameDemand {
    /// Asks for a frame now (an ask already standing is enough).
    pub fn ask(&self) {
        let _ = self.0.try_send(());
    }
}

impl DemandWait {
    /// Waits until `due` or an ask, in short slices so that a stop is seen soon.
    pub fn wait_until(&self, running: &Running, due: Instant) -> Wake {
        loop {
            if running.stopped() {
                return Wake::Stopped;
            }
            let left = due.saturating_duration_since(Instant::now());
            if left.is_zero() {
                // An ask that came with the period is served by this frame too.
                let _ = self.0.try_recv();
                return Wake::Due;
            }
            match self.0.recv_timeout(left.min(STOP_POLL)) {
                Ok(()) => return Wake::Asked,
                Err(RecvTimeoutError::Timeout) => {}
                // Nobody can ask any more: the period alone paces.
                Err(RecvTimeoutError::Disconnected) => {
                    return if running.sleep_until(due) {
                        Wake::Due
                    } else {
                        Wake::Stopped
                    };
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::newest::{NewestThread, Turn};

    const PATIENCE: Duration = Duration::from_secs(30);

    /// A producer with a period far longer than any test: every item it hands on was asked for.
    fn slow_producer(wait: DemandWait) -> NewestThread<Wake> {
        let mut due = Instant::now() + Duration::from_secs(3600);
        NewestThread::spawn("demand-test", move |running: &Running| {
            match wait.wait_until(running, due) {
                Wake::Stopped => Turn::Done,
                wake => {
                    due = Instant::now() + Duration::from_secs(3600);
                    Turn::Item(wake)
                }
            }
        })
        .unwrap()
    }

    #[test]
    fn an_ask_brings_a_frame_long_before_the_period() {
        let (demand, wait) = frame_demand();
        let producer = slow_producer(wait);
        for _ in 0..3 {
            demand.ask();
            assert_eq!(producer.items().recv_timeout(PATIENCE), Ok(Wake::Asked));
        }
    }

    #[test]
    fn asks_while_one_stands_bring_one_frame() {
        let (demand, wait) = frame_demand();
        for _ in 0..5 {
            demand.ask();
        }
        let producer = slow_producer(wait);
        assert_eq!(producer.items().recv_timeout(PATIENCE), Ok(Wake::Asked));
        // The other four asks were the same ask: nothing more comes.
        assert!(
            producer
                .items()
                .recv_timeout(Duration::from_millis(200))
                .is_err()
        );
    }

    #[test]
    fn without_asks_the_period_paces_and_a_stop_ends_the_wait() {
        let (demand, wait) = frame_demand();
        let mut due = Instant::now();
        let mut producer = NewestThread::spawn("demand-test", move |running: &Running| match wait
            .wait_until(running, due)
        {
            Wake::Stopped => Turn::Done,
            wake => {
                due += Duration::from_millis(5);
                Turn::Item(wake)
            }
        })
        .unwrap();
        assert_eq!(producer.items().recv_timeout(PATIENCE), Ok(Wake::Due));
        drop(demand);
        assert_eq!(producer.items().recv_timeout(PATIENCE), Ok(Wake::Due));
        producer.stop();
    }
}
