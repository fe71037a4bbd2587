//! A camera source that renders the simulated scene at the configured rate on its own thread
//! and hands frames over a bounded(1) channel, newest wins.

use super::arm_model::TrueArmState;
use super::render::{RenderOptions, Renderer};
use super::rng::mix64;
use super::world::World;
use crate::camera::{CameraError, Frame, FrameSource};
use crossbeam_channel::{Receiver, RecvTimeoutError, TrySendError, bounded};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Longest sleep between checks of the stop flag.
const STOP_POLL: Duration = Duration::from_millis(20);

/// What the simulated camera looks at; the simulator backend updates it as the arm moves.
#[derive(Debug, Clone)]
pub struct SimScene {
    pub world: World,
    pub arm: TrueArmState,
    /// Modelled time, ms: stamped on the frames.
    pub time_ms: u64,
}

pub struct SimSource {
    frames: Receiver<Frame>,
    stop: Arc<AtomicBool>,
    rendered: Arc<AtomicU64>,
    worker: Option<JoinHandle<()>>,
}

impl SimSource {
    /// Starts rendering `scene` at `fps` frames per second (wall clock). Frame `n` uses the
    /// noise seed derived from `seed` and `n`.
    pub fn spawn(
        renderer: Arc<Renderer>,
        scene: Arc<Mutex<SimScene>>,
        options: RenderOptions,
        fps: u32,
        seed: u64,
    ) -> Result<SimSource, CameraError> {
        let (tx, rx) = bounded::<Frame>(1);
        let drain = rx.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = Arc::clone(&stop);
        let rendered = Arc::new(AtomicU64::new(0));
        let rendered_count = Arc::clone(&rendered);
        let period = Duration::from_secs_f64(1.0 / f64::from(fps.max(1)));
        let worker = std::thread::Builder::new()
            .name("sim-camera".into())
            .spawn(move || {
                let start = Instant::now();
                let mut seq = 0u64;
                while !stop_flag.load(Ordering::Relaxed) {
                    let snapshot = match scene.lock() {
                        Ok(s) => s.clone(),
                        Err(_) => break,
                    };
                    let mut frame = renderer.render(
                        &snapshot.world,
                        &snapshot.arm,
                        &options,
                        mix64(seed ^ seq),
                    );
                    frame.seq = seq;
                    frame.timestamp_ms = snapshot.time_ms;
                    match tx.try_send(frame) {
                        Ok(()) => {}
                        Err(TrySendError::Full(frame)) => {
                            // Newest wins: drop the frame nobody took yet.
                            let _ = drain.try_recv();
                            let _ = tx.try_send(frame);
                        }
                        Err(TrySendError::Disconnected(_)) => break,
                    }
                    seq += 1;
                    rendered_count.store(seq, Ordering::Relaxed);
                    let due = start + period.mul_f64(seq as f64);
                    loop {
                        let now = Instant::now();
                        if now >= due || stop_flag.load(Ordering::Relaxed) {
                            break;
                        }
                        std::thread::sleep((due - now).min(STOP_POLL));
                    }
                }
            })
            .map_err(|e| CameraError::Device(format!("cannot start the camera thread: {e}")))?;
        Ok(SimSource {
            frames: rx,
            stop,
            rendered,
            worker: Some(worker),
        })
    }

    /// The channel frames arrive on (for `crossbeam_channel::select!`).
    pub fn frames(&self) -> &Receiver<Frame> {
        &self.frames
    }

    /// Frames rendered so far (taken or dropped).
    pub fn rendered(&self) -> u64 {
        self.rendered.load(Ordering::Relaxed)
    }

    /// Stops the thread and waits for it.
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl Drop for SimSource {
    fn drop(&mut self) {
        self.stop();
    }
}

impl FrameSource for SimSource {
    fn next_frame(&mut self, timeout: Duration) -> Result<Frame, CameraError> {
        match self.frames.recv_timeout(timeout) {
            Ok(f) => Ok(f),
            Err(RecvTimeoutError::Timeout) => Err(CameraError::Timeout),
            Err(RecvTimeoutError::Disconnected) => Err(CameraError::Closed),
        }
    }
}
