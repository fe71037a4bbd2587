//! Any [`FrameSource`] on its own thread for a consumer that must never wait on it (the
//! console): frames are paced at a period, stamped on the consumer's clock (so that "a frame
//! taken after the arm settled" compares like with like), and the newest one wins; a look
//! that waits asks for the next one at once ([`super::demand`]). How the source ended (a
//! folder's last image, an unplugged camera) arrives once on its own channel.

use super::demand::{FrameDemand, Wake, frame_demand};
use super::newest::{NewestThread, Running, Turn};
use super::{CameraError, Frame, FrameSource};
use crossbeam_channel::{Receiver, bounded};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The consumer's clock, ms.
pub type Clock = Arc<dyn Fn() -> u64 + Send + Sync>;

/// How long one wait for the source lasts before the thread looks at its stop flag.
const POLL: Duration = Duration::from_millis(200);

pub struct CameraFeed {
    thread: NewestThread<Frame>,
    demand: FrameDemand,
    ended: Receiver<CameraError>,
    /// How the source ended, once [`CameraFeed::frame_after`] has heard it: every later
    /// wait says it again (a folder's unreadable image), not a bare time-out.
    why_ended: std::sync::OnceLock<CameraError>,
}

impl CameraFeed {
    /// Starts pulling frames from `source`, one per `period`, and at once when asked
    /// ([`CameraFeed::demand`]).
    pub fn spawn(
        mut source: Box<dyn FrameSource + Send>,
        period: Duration,
        clock: Clock,
    ) -> Result<CameraFeed, CameraError> {
        let (end_tx, ended) = bounded::<CameraError>(1);
        let (demand, asks) = frame_demand();
        let mut due = Instant::now();
        let thread = NewestThread::spawn("camera-feed", move |running: &Running| {
            if asks.wait_until(running, due) == Wake::Stopped {
                return Turn::Done;
            }
            let started = Instant::now();
            match source.next_frame(POLL) {
                Ok(mut frame) => {
                    frame.timestamp_ms = clock();
                    due = started + period;
                    Turn::Item(frame)
                }
                Err(CameraError::Timeout) => Turn::Again,
                Err(e) => {
                    let _ = end_tx.try_send(e);
                    Turn::Done
                }
            }
        })
        .map_err(|e| CameraError::Device(format!("cannot start the camera thread: {e}")))?;
        Ok(CameraFeed {
            thread,
            demand,
            ended,
            why_ended: std::sync::OnceLock::new(),
        })
    }

    pub fn frames(&self) -> &Receiver<Frame> {
        self.thread.items()
    }

    /// Asks for a frame now: a look that waits need not wait for the next period.
    pub fn demand(&self) -> FrameDemand {
        self.demand.clone()
    }

    /// The first frame stamped at or after `asked_ms` on the feed's clock (an older one may
    /// show the arm still moving), waiting at most `patience`. A time-out, or how the source
    /// ended when it did, is the error.
    pub fn frame_after(&self, asked_ms: u64, patience: Duration) -> Result<Frame, CameraError> {
        let deadline = Instant::now() + patience;
        loop {
            self.demand.ask();
            let left = deadline.saturating_duration_since(Instant::now());
            match self.frames().recv_timeout(left) {
                Ok(f) if f.timestamp_ms >= asked_ms => return Ok(f),
                Ok(_) => {}
                Err(_) => {
                    if let Ok(why) = self.ended().try_recv() {
                        let _ = self.why_ended.set(why);
                    }
                    return Err(self
                        .why_ended
                        .get()
                        .cloned()
                        .unwrap_or(CameraError::Timeout));
                }
            }
        }
    }

    /// Receives once, when the source has ended (and why).
    pub fn ended(&self) -> &Receiver<CameraError> {
        &self.ended
    }

    /// Stops the thread and waits for it (at most one poll or one period step).
    pub fn stop(&mut self) {
        self.thread.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder whose next image cannot be read, say.
    struct Unreadable;

    impl FrameSource for Unreadable {
        fn next_frame(&mut self, _timeout: Duration) -> Result<Frame, CameraError> {
            Err(CameraError::Device("b.png: a named pipe".into()))
        }
    }

    #[test]
    fn every_wait_after_the_source_ended_says_why() {
        // The first wait heard the reason; a sort run's later looks got a bare time-out.
        let feed = CameraFeed::spawn(
            Box::new(Unreadable),
            Duration::from_millis(10),
            Arc::new(|| 0),
        )
        .unwrap();
        for _ in 0..3 {
            let err = feed.frame_after(0, Duration::from_secs(5)).unwrap_err();
            assert_eq!(err, CameraError::Device("b.png: a named pipe".into()));
        }
    }
}
