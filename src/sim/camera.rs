//! A camera source that renders the simulated scene at the configured rate on its own thread
//! and hands the frames on, newest wins ([`crate::camera::newest`]).

use super::arm_model::TrueArmState;
use super::render::{RenderOptions, Renderer};
use super::rng::mix64;
use super::world::World;
use crate::camera::newest::{NewestThread, Running, Turn};
use crate::camera::{CameraError, Frame, FrameSource};
use crossbeam_channel::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What the simulated camera looks at; the simulator backend updates it as the arm moves.
#[derive(Debug, Clone)]
pub struct SimScene {
    pub world: World,
    pub arm: TrueArmState,
    /// Modelled time, ms: stamped on the frames.
    pub time_ms: u64,
}

pub struct SimSource {
    thread: NewestThread<Frame>,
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
        let period = Duration::from_secs_f64(1.0 / f64::from(fps.max(1)));
        let start = Instant::now();
        let mut seq = 0u64;
        let thread = NewestThread::spawn("sim-camera", move |running: &Running| {
            if !running.sleep_until(start + period.mul_f64(seq as f64)) {
                return Turn::Done;
            }
            let snapshot = match scene.lock() {
                Ok(s) => s.clone(),
                Err(_) => return Turn::Done,
            };
            let mut frame =
                renderer.render(&snapshot.world, &snapshot.arm, &options, mix64(seed ^ seq));
            frame.seq = seq;
            frame.timestamp_ms = snapshot.time_ms;
            seq += 1;
            Turn::Item(frame)
        })
        .map_err(|e| CameraError::Device(format!("cannot start the camera thread: {e}")))?;
        Ok(SimSource { thread })
    }

    /// The channel frames arrive on (for `crossbeam_channel::select!`).
    pub fn frames(&self) -> &Receiver<Frame> {
        self.thread.items()
    }

    /// Frames rendered so far (taken or dropped).
    pub fn rendered(&self) -> u64 {
        self.thread.handed_on()
    }

    /// Stops the thread and waits for it.
    pub fn stop(&mut self) {
        self.thread.stop();
    }
}

impl FrameSource for SimSource {
    fn next_frame(&mut self, timeout: Duration) -> Result<Frame, CameraError> {
        match self.frames().recv_timeout(timeout) {
            Ok(f) => Ok(f),
            Err(RecvTimeoutError::Timeout) => Err(CameraError::Timeout),
            Err(RecvTimeoutError::Disconnected) => Err(CameraError::Closed),
        }
    }
}
