//! The simulator backend: the in-process firmware model drives the arm's physics, the physics
//! moves the world (a held cube goes with the jaws), and the camera renders from wherever the
//! arm truly is.
//!
//! The console sees it exactly as it sees the rig: [`SimRig`] is a [`Transport`] that speaks the
//! original firmware's protocol, and [`SimRig::camera`] is a frame source. The ground truth is
//! behind [`SimRig::truth`], for tests, reports and the "sim truth" overlay only.
//!
//! Time: reads move the simulated clock. Without a time scale the clock jumps to the next thing
//! that happens (a headless run goes as fast as the CPU allows); with one it follows the wall
//! clock (the live console).

use super::arm_model::{ArmModel, ArmPhysics, TrueArmState};
use super::camera::{SimScene, SimSource};
use super::firmware::{Faults, Scenario, SimLink};
use super::grasp::MissReason;
use super::render::{RenderOptions, Renderer};
use super::world::{DropOutcome, GraspOutcome, World};
use crate::camera::Frame;
use crate::config::{Config, JointBiasDeg, Sim};
use crate::kinematics::DhChain;
use crate::servo::{Transport, TransportError};
use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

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
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::NoSimSection => write!(
                f,
                "the simulator needs a [sim] section in the config (see config/visarm.toml)"
            ),
            SimError::Scene(m) => write!(f, "cannot build the simulated scene: {m}"),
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

/// Ground truth of the simulated world: the scene the camera renders and what happened in it.
/// Never for the decision path (vision, planning, the sort engine).
#[derive(Debug, Clone)]
pub struct Truth {
    scene: Arc<Mutex<SimScene>>,
    events: Arc<Mutex<Vec<RigEvent>>>,
}

impl Truth {
    /// A copy of the world and the true arm state now.
    pub fn scene(&self) -> SimScene {
        lock(&self.scene).clone()
    }

    /// Everything that happened so far.
    pub fn events(&self) -> Vec<RigEvent> {
        lock(&self.events).clone()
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

/// The simulated rig behind the serial protocol.
pub struct SimRig {
    link: SimLink,
    physics: ArmPhysics,
    chain: DhChain,
    truth: Truth,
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
        let mut link =
            SimLink::from_config(&config.serial, options.faults, options.scenario.clone());
        if let Some(scale) = options.time_scale {
            link = link.paced(scale);
        }
        let boot = link.channel_angles().map(f64::from);
        let mut physics = ArmPhysics::new(model, boot, options.seed);
        let arm = physics.settle(boot, false);
        let truth = Truth {
            scene: Arc::new(Mutex::new(SimScene {
                world,
                arm,
                time_ms: 0,
            })),
            events: Arc::new(Mutex::new(Vec::new())),
        };
        let jaws = jaws_for(&truth.scene().world, &arm);
        Ok(SimRig {
            link,
            physics,
            chain,
            truth,
            physics_ms: 0,
            tick_ms: sim.physics_tick_ms,
            jaws,
            stalled: false,
        })
    }

    /// The ground truth, for tests, reports and the truth overlay.
    pub fn truth(&self) -> Truth {
        self.truth.clone()
    }

    /// Simulated time so far, ms.
    pub fn modelled_ms(&self) -> u64 {
        self.physics_ms
    }

    /// A live camera: renders the scene as the arm truly is at `fps` frames per wall second.
    pub fn camera(&self, renderer: Arc<Renderer>, options: RenderOptions, fps: u32) -> SimSource {
        let seed = self.physics_ms ^ 0x5eed;
        SimSource::spawn(renderer, self.truth.scene.clone(), options, fps, seed)
    }

    /// One frame of the scene now (a headless run's camera), noise seeded by `seed`.
    pub fn snapshot(&self, renderer: &Renderer, options: &RenderOptions, seed: u64) -> Frame {
        let scene = self.truth.scene();
        let mut frame = renderer.render(&scene.world, &scene.arm, options, seed);
        frame.timestamp_ms = scene.time_ms;
        frame
    }

    /// Lets simulated time pass with nobody reading (the arm settles, the world moves on).
    pub fn idle_until(&mut self, ms: u64) {
        while self.link.now_ms() < ms {
            let to = (self.link.now_ms() + self.tick_ms).min(ms);
            self.link.advance_to(to);
            self.step_physics();
        }
    }

    /// Runs the physics up to the link's clock, a tick at a time, following the firmware's
    /// PWM angles.
    fn step_physics(&mut self) {
        let now = self.link.now_ms();
        while self.physics_ms < now {
            let t = (self.physics_ms + self.tick_ms).min(now);
            let servo = self.link.firmware().channel_angles_at(t).map(f64::from);
            let dt = (t - self.physics_ms) as f64;
            self.physics_ms = t;
            self.advance_arm(servo, dt, t);
        }
    }

    fn advance_arm(&mut self, servo: [f64; 6], dt_ms: f64, t: u64) {
        let mut scene = lock(&self.truth.scene);
        let holding = scene.world.held().is_some();
        let arm = self.physics.step(servo, dt_ms, holding);
        let tool = arm.tool_pose(&self.chain);
        let mut events = Vec::new();
        match (self.jaws, jaws_for(&scene.world, &arm)) {
            (Jaws::Open, Jaws::Closed) => {
                self.jaws = Jaws::Closed;
                events.push(match scene.world.close_gripper(&tool) {
                    GraspOutcome::Grasped { cube, .. } => RigEvent::Grasped {
                        at_ms: t,
                        cube,
                        color: scene.world.cubes[cube].color.clone(),
                    },
                    GraspOutcome::Missed { cube, reason, .. } => RigEvent::Missed {
                        at_ms: t,
                        cube,
                        reason,
                    },
                    GraspOutcome::AlreadyHolding { cube } => RigEvent::Grasped {
                        at_ms: t,
                        cube,
                        color: scene.world.cubes[cube].color.clone(),
                    },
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
        lock(&self.truth.events).extend(events);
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
        self.link.write(bytes)
    }

    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        loop {
            let step_to = (self.link.now_ms() + self.tick_ms).min(deadline_ms);
            let bytes = self.link.read(step_to)?;
            self.step_physics();
            if !bytes.is_empty() || self.link.now_ms() >= deadline_ms {
                return Ok(bytes);
            }
        }
    }

    fn now_ms(&mut self) -> u64 {
        self.link.now_ms()
    }

    fn reopen(&mut self) -> Result<(), TransportError> {
        self.link.reopen()?;
        self.step_physics();
        Ok(())
    }

    fn name(&self) -> String {
        "built-in simulator".to_string()
    }
}
