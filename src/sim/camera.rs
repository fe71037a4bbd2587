//! A camera source that renders the simulated scene at the configured rate on its own thread
//! and hands the frames on, newest wins ([`crate::camera::newest`]); a look that waits asks
//! for a frame at once ([`crate::camera::demand`]).

use super::arm_model::TrueArmState;
use super::render::{RenderOptions, Renderer};
use super::rng::mix64;
use super::world::World;
use crate::camera::demand::{FrameDemand, Wake, frame_demand};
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
    demand: FrameDemand,
}

impl SimSource {
    /// Starts rendering `scene` at `fps` frames per second (wall clock), and at once when
    /// asked ([`SimSource::demand`]). Frame `n` uses the noise seed derived from `seed` and `n`.
    pub fn spawn(
        renderer: Arc<Renderer>,
        scene: Arc<Mutex<SimScene>>,
        options: RenderOptions,
        fps: u32,
        seed: u64,
    ) -> Result<SimSource, CameraError> {
        let period = Duration::from_secs_f64(1.0 / f64::from(fps.max(1)));
        let (demand, asks) = frame_demand();
        let mut due = Instant::now();
        let mut seq = 0u64;
        let thread = NewestThread::spawn("sim-camera", move |running: &Running| {
            if asks.wait_until(running, due) == Wake::Stopped {
                return Turn::Done;
            }
            due = Instant::now() + period;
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
        Ok(SimSource { thread, demand })
    }

    /// Asks for a frame now: a look that waits need not wait for the next period.
    pub fn demand(&self) -> FrameDemand {
        self.demand.clone()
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
        self.demand.ask();
        match self.frames().recv_timeout(timeout) {
            Ok(f) => Ok(f),
            Err(RecvTimeoutError::Timeout) => Err(CameraError::Timeout),
            Err(RecvTimeoutError::Disconnected) => Err(CameraError::Closed),
        }
    }
}
