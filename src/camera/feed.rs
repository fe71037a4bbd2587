//! Any [`FrameSource`] on its own thread for a consumer that must never wait on it (the
//! console): frames are paced at a period, stamped on the consumer's clock (so that "a frame
//! taken after the arm settled" compares like with like), and the newest one wins. How the
//! source ended (a folder's last image, an unplugged camera) arrives once on its own channel.

use super::{CameraError, Frame, FrameSource};
use crossbeam_channel::{Receiver, TrySendError, bounded};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The consumer's clock, ms.
pub type Clock = Arc<dyn Fn() -> u64 + Send + Sync>;

/// How long one wait for the source lasts before the thread looks at its stop flag.
const POLL: Duration = Duration::from_millis(200);

pub struct CameraFeed {
    frames: Receiver<Frame>,
    ended: Receiver<CameraError>,
    stop: Arc<AtomicBool>,
    worker: Option<JoinHandle<()>>,
}

impl CameraFeed {
    /// Starts pulling frames from `source`, at most one per `period`.
    pub fn spawn(
        mut source: Box<dyn FrameSource + Send>,
        period: Duration,
        clock: Clock,
    ) -> Result<CameraFeed, CameraError> {
        let (tx, frames) = bounded::<Frame>(1);
        let drain = frames.clone();
        let (end_tx, ended) = bounded::<CameraError>(1);
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = Arc::clone(&stop);
        let worker = std::thread::Builder::new()
            .name("camera-feed".into())
            .spawn(move || {
                while !stop_flag.load(Ordering::Relaxed) {
                    let started = Instant::now();
                    let mut frame = match source.next_frame(POLL) {
                        Ok(f) => f,
                        Err(CameraError::Timeout) => continue,
                        Err(e) => {
                            let _ = end_tx.try_send(e);
                            return;
                        }
                    };
                    frame.timestamp_ms = clock();
                    match tx.try_send(frame) {
                        Ok(()) => {}
                        Err(TrySendError::Full(frame)) => {
                            // Newest wins: drop the frame nobody took yet.
                            let _ = drain.try_recv();
                            let _ = tx.try_send(frame);
                        }
                        Err(TrySendError::Disconnected(_)) => return,
                    }
                    let rest = period.saturating_sub(started.elapsed());
                    sleep_unless_stopped(rest, &stop_flag);
                }
            })
            .map_err(|e| CameraError::Device(format!("cannot start the camera thread: {e}")))?;
        Ok(CameraFeed {
            frames,
            ended,
            stop,
            worker: Some(worker),
        })
    }

    pub fn frames(&self) -> &Receiver<Frame> {
        &self.frames
    }

    /// Receives once, when the source has ended (and why).
    pub fn ended(&self) -> &Receiver<CameraError> {
        &self.ended
    }

    /// Stops the thread and waits for it (at most one poll or one period step).
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.frames.try_recv();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl Drop for CameraFeed {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Sleeps `total` in short slices so that a stop is seen soon.
fn sleep_unless_stopped(total: Duration, stop: &AtomicBool) {
    let slice = Duration::from_millis(50);
    let end = Instant::now() + total;
    while !stop.load(Ordering::Relaxed) {
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return;
        }
        std::thread::sleep(left.min(slice));
    }
}
