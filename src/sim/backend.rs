//! The simulator backend: the in-process firmware model drives the arm's physics, the physics
//! moves the world (a held cube goes with the jaws), and the camera renders from wherever the
//! arm truly is.
//!
//! The console sees it exactly as it sees the rig: [`SimRig`] is a [`Transport`] that speaks the
//! original firmware's protocol, and [`SimRig::camera`] is a frame source. The ground truth is
//! behind [`SimRig::truth`], for tests, reports and the "sim truth" overlay only.
//!
//! Time: one [`SimClock`]. Without a time scale it jumps to the next thing that happens when the
//! driver waits (a headless run goes as fast as the CPU allows); with one it follows the wall
//! clock by itself and a thread keeps the physics, the world and the camera's scene up with it
//! while the bus is idle (the live console).

use super::arm_model::{ArmModel, ArmPhysics, TrueArmState};
use super::camera::{SimScene, SimSource};
use super::clock::SimClock;
use super::firmware::link::LIVE_WAIT_WALL;
use super::firmware::{Faults, Scenario, SimLink};
use super::grasp::MissReason;
use super::render::{RenderOptions, Renderer};
use super::world::{DropOutcome, GraspOutcome, World};
use crate::camera::{CameraError, Frame};
use crate::config::{Config, JointBiasDeg, Sim};
use crate::kinematics::DhChain;
use crate::servo::{Transport, TransportError};
use std::collections::VecDeque;
use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

/// What to simulate beyond the config: the scene, the arm's bias, faults and pacing.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    pub seed: u64,
    pub cube_count: usize,
    /// Replaces `[sim.arm].bias_deg` (e.g. from `--sim-bias`).
    pub bias: Option<JointBiasDeg>,
    pub faults: Faults,
    pub scenario: Scenario,
    /// Wall seconds per simulated second; `None` runs as fast as the CPU allows.
    pub time_scale: Option<f64>,
}

impl SimOptions {
    /// The config's scene (`[sim].seed`, `[sim].cube_count`), no faults, as fast as possible.
    pub fn from_sim(sim: &Sim) -> SimOptions {
        SimOptions {
            seed: sim.seed,
            cube_count: sim.cube_count as usize,
            bias: None,
            faults: Faults::none(),
            scenario: Scenario::default(),
            time_scale: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The config has no `[sim]` section.
    NoSimSection,
    Scene(String),
    /// The live clock's thread could not be started.
    Thread(std::io::ErrorKind),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::NoSimSection => write!(
                f,
                "the simulator needs a [sim] section in the config (see config/visarm.toml)"
            ),
            SimError::Scene(m) => write!(f, "cannot build the simulated scene: {m}"),
            SimError::Thread(kind) => {
                write!(f, "cannot start the simulator's clock thread: {kind}")
            }
        }
    }
}

impl std::error::Error for SimError {}

/// Something that happened in the simulated world, at simulated time `at_ms`.
#[derive(Debug, Clone, PartialEq)]
pub enum RigEvent {
    Grasped {
        at_ms: u64,
        cube: usize,
        color: String,
    },
    Missed {
        at_ms: u64,
        cube: Option<usize>,
        reason: MissReason,
    },
    Released {
        at_ms: u64,
        outcome: DropOutcome,
    },
    GripperStalled {
        at_ms: u64,
    },
}

/// How many world events the truth keeps; older ones are dropped, readers keep a cursor.
const EVENTS_KEPT: usize = 4096;

/// The world's events, numbered from 0, the last [`EVENTS_KEPT`] of them.
#[derive(Debug, Default)]
struct EventLog {
    /// The number of the oldest event kept.
    first: u64,
    kept: VecDeque<RigEvent>,
}

impl EventLog {
    fn extend(&mut self, events: impl IntoIterator<Item = RigEvent>) {
        for e in events {
            if self.kept.len() >= EVENTS_KEPT {
                self.kept.pop_front();
                self.first += 1;
            }
            self.kept.push_back(e);
        }
    }
}

/// Ground truth of the simulated world: the scene the camera renders and what happened in it.
/// Never for the decision path (vision, planning, the sort engine).
#[derive(Debug, Clone)]
pub struct Truth {
    scene: Arc<Mutex<SimScene>>,
    events: Arc<Mutex<EventLog>>,
}

impl Truth {
    /// A copy of the world and the true arm state now.
    pub fn scene(&self) -> SimScene {
        lock(&self.scene).clone()
    }

    /// The events numbered `cursor` and later that are still kept, and the cursor to pass next
    /// time. Start with 0.
    pub fn events_since(&self, cursor: u64) -> (Vec<RigEvent>, u64) {
        let log = lock(&self.events);
        let skip = cursor.saturating_sub(log.first);
        let new: Vec<RigEvent> = log
            .kept
            .iter()
            .skip(usize::try_from(skip).unwrap_or(usize::MAX))
            .cloned()
            .collect();
        (new, log.first + log.kept.len() as u64)
    }

    /// Changes the world (tests place cubes where they want them).
    pub fn edit_world(&self, edit: impl FnOnce(&mut World)) {
        edit(&mut lock(&self.scene).world);
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Whether the jaws are apart (a cube fits between them) or together.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Jaws {
    Open,
    Closed,
}

/// Most physics steps one catch-up of a live rig takes; more time behind makes them longer.
const LIVE_CATCH_UP_STEPS: u64 = 200;

/// How often a live rig's clock thread brings the physics up to the wall clock, wall time.
const LIVE_TICK_WALL: Duration = Duration::from_millis(10);

/// The simulated rig behind the serial protocol. On a live clock a thread of its own keeps the
/// physics and the world up with the wall clock while nobody talks to the firmware.
pub struct SimRig {
    core: Arc<Mutex<RigCore>>,
    clock: SimClock,
    truth: Truth,
    ticker: Option<Ticker>,
}

/// The host's lines as the simulated firmware received them (see [`SimRig::wiretap`]).
#[derive(Clone)]
pub struct Wiretap(Arc<Mutex<RigCore>>);

impl Wiretap {
    /// The lines received so far, the last few thousand.
    pub fn written_lines(&self) -> Vec<String> {
        lock(&self.0).link.written_lines().to_vec()
    }
}

/// The firmware, the physics and the world, advanced together to the clock's now.
struct RigCore {
    link: SimLink,
    physics: ArmPhysics,
    chain: DhChain,
    scene: Arc<Mutex<SimScene>>,
    events: Arc<Mutex<EventLog>>,
    physics_ms: u64,
    tick_ms: u64,
    jaws: Jaws,
    stalled: bool,
}

impl SimRig {
    /// A board powered on at simulated time 0 with the scene of `options`.
    pub fn new(config: &Config, options: &SimOptions) -> Result<SimRig, SimError> {
        let sim = config.sim.as_ref().ok_or(SimError::NoSimSection)?;
        let world = World::generate(config, sim, options.cube_count, options.seed)
            .map_err(|e| SimError::Scene(e.to_string()))?;
        let mut model = ArmModel::from_config(config, sim);
        if let Some(bias) = options.bias {
            model = model.with_bias(bias);
        }
        let chain = model.chain.clone();
        let mut link = SimLink::for_config(config, options.faults, options.scenario.clone());
        if let Some(scale) = options.time_scale {
            link = link.paced(scale);
        }
        let clock = link.clock().clone();
        let boot = link.channel_angles().map(f64::from);
        let mut physics = ArmPhysics::new(model, boot, options.seed);
        let arm = physics.settle(boot, false);
        let jaws = jaws_for(&world, &arm);
        let truth = Truth {
            scene: Arc::new(Mutex::new(SimScene {
                world,
                arm,
                time_ms: 0,
            })),
            events: Arc::new(Mutex::new(EventLog::default())),
        };
        let core = Arc::new(Mutex::new(RigCore {
            link,
            physics,
            chain,
            scene: truth.scene.clone(),
            events: truth.events.clone(),
            physics_ms: 0,
            tick_ms: sim.physics_tick_ms,
            jaws,
            stalled: false,
        }));
        let ticker = match clock.time_scale() {
            Some(_) => Some(Ticker::spawn(core.clone())?),
            None => None,
        };
        Ok(SimRig {
            core,
            clock,
            truth,
            ticker,
        })
    }

    /// The ground truth, for tests, reports and the truth overlay.
    pub fn truth(&self) -> Truth {
        self.truth.clone()
    }

    /// The simulator's clock: the console changes its time scale through it.
    pub fn clock(&self) -> SimClock {
        self.clock.clone()
    }

    /// Whether a thread keeps the world up with the wall clock.
    pub fn is_live(&self) -> bool {
        self.ticker.is_some()
    }

    /// Simulated time the physics has reached, ms.
    pub fn modelled_ms(&self) -> u64 {
        lock(&self.core).physics_ms
    }

    /// The host's lines as the firmware received them, the last few thousand.
    pub fn written_lines(&self) -> Vec<String> {
        lock(&self.core).link.written_lines().to_vec()
    }

    /// The same lines, readable after the rig moved into the bus thread: what the device
    /// received is what safety is checked on, not what the host says it sent.
    pub fn wiretap(&self) -> Wiretap {
        Wiretap(self.core.clone())
    }

    /// A live camera: renders the scene as the arm truly is at `fps` frames per wall second.
    pub fn camera(
        &self,
        renderer: Arc<Renderer>,
        options: RenderOptions,
        fps: u32,
    ) -> Result<SimSource, CameraError> {
        let seed = self.modelled_ms() ^ 0x5eed;
        SimSource::spawn(renderer, self.truth.scene.clone(), options, fps, seed)
    }

    /// One frame of the scene now (a headless run's camera), noise seeded by `seed`.
    pub fn snapshot(&self, renderer: &Renderer, options: &RenderOptions, seed: u64) -> Frame {
        let scene = self.truth.scene();
        let mut frame = renderer.render(&scene.world, &scene.arm, options, seed);
        frame.timestamp_ms = scene.time_ms;
        frame
    }

    /// Lets simulated time pass with nobody reading (the arm settles, the world moves on); on a
    /// live clock this takes the scaled wall time.
    pub fn idle_until(&mut self, ms: u64) {
        self.catch_up();
        while self.clock.now_ms() < ms {
            self.clock.wait_until(ms, LIVE_WAIT_WALL);
            self.catch_up();
        }
    }

    /// Brings the firmware and the physics to the clock's now; when the firmware next acts.
    fn catch_up(&self) -> Option<u64> {
        lock(&self.core).catch_up()
    }
}

impl Drop for SimRig {
    fn drop(&mut self) {
        if let Some(t) = self.ticker.take() {
            t.stop();
        }
    }
}

/// The live rig's clock thread.
struct Ticker {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<()>,
}

impl Ticker {
    fn spawn(core: Arc<Mutex<RigCore>>) -> Result<Ticker, SimError> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("sim-clock".into())
            .spawn(move || {
                while !flag.load(Ordering::Relaxed) {
                    lock(&core).catch_up();
                    std::thread::sleep(LIVE_TICK_WALL);
                }
            })
            .map_err(|e| SimError::Thread(e.kind()))?;
        Ok(Ticker { stop, thread })
    }

    fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.thread.join();
    }
}

impl RigCore {
    fn catch_up(&mut self) -> Option<u64> {
        let next = self.link.poll();
        self.step_physics();
        next
    }

    /// Runs the physics up to the link's clock, a tick at a time, following the firmware's
    /// PWM angles.
    fn step_physics(&mut self) {
        let now = self.link.clock().now_ms();
        // Live, a starved CPU must not leave the physics ever further behind the wall clock:
        // past a bound it catches up in coarser steps (a headless run keeps its exact ticks).
        let behind = now.saturating_sub(self.physics_ms);
        let tick_ms = if self.link.clock().time_scale().is_some() {
            self.tick_ms.max(behind / LIVE_CATCH_UP_STEPS)
        } else {
            self.tick_ms
        };
        while self.physics_ms < now {
            let t = (self.physics_ms + tick_ms).min(now);
            let servo = self.link.firmware().channel_deg_at(t);
            let dt = (t - self.physics_ms) as f64;
            self.physics_ms = t;
            self.advance_arm(servo, dt, t);
        }
    }

    fn advance_arm(&mut self, servo: [f64; 6], dt_ms: f64, t: u64) {
        let mut scene = lock(&self.scene);
        let holding = scene.world.held().is_some();
        let arm = self.physics.step(servo, dt_ms, holding);
        let tool = arm.tool_pose(&self.chain);
        let mut events = Vec::new();
        match (self.jaws, jaws_for(&scene.world, &arm)) {
            (Jaws::Open, Jaws::Closed) => {
                self.jaws = Jaws::Closed;
                let grasped = |world: &World, cube: usize| RigEvent::Grasped {
                    at_ms: t,
                    cube,
                    color: world
                        .cubes
                        .get(cube)
                        .map(|c| c.color.clone())
                        .unwrap_or_default(),
                };
                events.push(match scene.world.close_gripper(&tool) {
                    GraspOutcome::Grasped { cube, .. } => grasped(&scene.world, cube),
                    GraspOutcome::Missed { cube, reason, .. } => RigEvent::Missed {
                        at_ms: t,
                        cube,
                        reason,
                    },
                    GraspOutcome::AlreadyHolding { cube } => grasped(&scene.world, cube),
                });
            }
            (Jaws::Closed, Jaws::Open) => {
                self.jaws = Jaws::Open;
                if let Some(outcome) = scene.world.open_gripper(&tool) {
                    events.push(RigEvent::Released { at_ms: t, outcome });
                }
            }
            _ => scene.world.carry(&tool),
        }
        // A cube grasped in this tick loads the arm (and stalls the jaws) from the next one.
        if arm.gripper_stalled && !self.stalled {
            events.push(RigEvent::GripperStalled { at_ms: t });
        }
        self.stalled = arm.gripper_stalled;
        scene.arm = arm;
        scene.time_ms = t;
        drop(scene);
        lock(&self.events).extend(events);
    }
}

/// The jaws count as closed once their free gap is narrower than a cube: closing past that
/// point is where a cube between them is gripped.
fn jaws_for(world: &World, arm: &TrueArmState) -> Jaws {
    if world.gripper.free_gap_mm(arm.gripper_deg) < world.cube_size_mm {
        Jaws::Closed
    } else {
        Jaws::Open
    }
}

impl Transport for SimRig {
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        let mut core = lock(&self.core);
        core.catch_up();
        core.link.write(bytes)
    }

    /// Waits on the simulator's clock without holding the world, so a live rig's clock thread
    /// and camera go on meanwhile.
    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        loop {
            // The clock is read before the model catches up to it: everything the firmware
            // printed up to `now` is then in `bytes`. Read after, a thread starved in between
            // saw the deadline pass while the echo due before it was not yet modelled, and
            // called an answering device silent.
            let now = self.clock.now_ms();
            let (bytes, next) = {
                let mut core = lock(&self.core);
                let next = core.catch_up();
                (core.link.take_unread(), next)
            };
            if !bytes.is_empty() || now >= deadline_ms {
                return Ok(bytes);
            }
            let to = next
                .filter(|&t| t > now && t <= deadline_ms)
                .unwrap_or(deadline_ms);
            self.clock.wait_until(to, LIVE_WAIT_WALL);
        }
    }

    fn now_ms(&mut self) -> u64 {
        self.clock.now_ms()
    }

    fn reopen(&mut self) -> Result<(), TransportError> {
        let pause_ms = lock(&self.core).link.reopen_pause_ms();
        self.idle_until(self.clock.now_ms() + pause_ms);
        let mut core = lock(&self.core);
        core.link.port_opened_now();
        core.step_physics();
        Ok(())
    }

    fn name(&self) -> String {
        "built-in simulator".to_string()
    }
}
