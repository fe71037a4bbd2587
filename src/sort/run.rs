//! Carries out the engine's actions on a rig: moves through the gate on the servo bus, waits on
//! the rig's clock, frames from its camera through a [`Perception`]. The one place where the
//! sort run does I/O; the console does the same through the bus thread instead.

use super::action::{Action, Outcome};
use super::engine::{Engine, EngineState};
use super::failure::FrameError;
use super::interpret::{self, MoveResult};
use super::observe::Perception;
use crate::camera::Frame;
use crate::servo::{Gate, ServoBus, Target, Transport};

/// What a rig gives the runner besides the bus.
pub trait RunRig {
    type Link: Transport;
    fn bus(&mut self) -> &mut ServoBus<Self::Link>;
    /// Lets `ms` of the rig's time pass with the arm standing.
    fn wait_ms(&mut self, ms: u64);
    /// The newest camera frame.
    fn frame(&mut self) -> Result<Frame, FrameError>;
}

/// Carries out one action and says what it gave.
pub fn execute<R: RunRig>(
    rig: &mut R,
    gate: &Gate,
    perception: &mut dyn Perception,
    action: &Action,
    commanded: &crate::joint::ArmJointsDeg,
) -> Outcome {
    match action {
        Action::Move {
            joints_deg,
            gripper_deg,
            ..
        } => {
            let target = Target {
                joints_deg: *joints_deg,
                gripper_deg: Some(*gripper_deg),
            };
            let bus = rig.bus();
            let result = match gate.plan(&target, bus.pose().as_ref()) {
                Err(refusal) => MoveResult::Refused {
                    refusal,
                    pose_known: bus.pose().is_some(),
                },
                Ok(plan) => match bus.move_to(&plan) {
                    Ok(report) if report.completed => MoveResult::Done,
                    Ok(_) => MoveResult::Stopped,
                    Err(error) => MoveResult::Failed {
                        pose_known: error.pose_known(),
                        error,
                    },
                },
            };
            interpret::moved(result)
        }
        Action::Wait { ms } => {
            rig.wait_ms(*ms);
            Outcome::Waited
        }
        Action::Look => {
            let frame = rig.frame();
            interpret::looked(perception, frame.as_ref().map_err(Clone::clone), commanded)
        }
        Action::CheckGrasp { expected, .. } => {
            let frame = rig.frame();
            interpret::checked(
                perception,
                frame.as_ref().map_err(Clone::clone),
                commanded,
                expected,
            )
        }
        Action::Align { expected, .. } => {
            let frame = rig.frame();
            interpret::aligned(perception, frame.as_ref().map_err(Clone::clone), expected)
        }
        Action::Finish => Outcome::Waited,
    }
}

/// Runs the engine until it finishes, faults or `max_actions` have run; `observe` sees every
/// action with its outcome (the report's hook).
pub fn run_to_end<R: RunRig>(
    engine: &mut Engine,
    rig: &mut R,
    gate: &Gate,
    perception: &mut dyn Perception,
    max_actions: usize,
    observe: &mut dyn FnMut(&Action, &Outcome),
) {
    engine.plan_for(rig.bus().firmware());
    let mut commanded = engine_pose(rig, gate, engine);
    for _ in 0..max_actions {
        let Some(action) = engine.next().cloned() else {
            return;
        };
        let outcome = execute(rig, gate, perception, &action, &commanded);
        if let (Action::Move { joints_deg, .. }, Outcome::Moved) = (&action, &outcome) {
            commanded = *joints_deg;
        }
        observe(&action, &outcome);
        engine.feed(outcome);
        if *engine.state() != EngineState::Running {
            return;
        }
    }
}

/// The engine starts from the pose the bus reports (servo angles back to joint angles); the
/// joints it is commanded to, or zeros when the bus never read a pose.
pub fn engine_pose<R: RunRig>(
    rig: &mut R,
    gate: &Gate,
    engine: &mut Engine,
) -> crate::joint::ArmJointsDeg {
    match rig.bus().last_angles() {
        Some(servo) => {
            let (q, gripper) = gate.map().joints_from_servos(&servo);
            engine.set_pose(q, gripper);
            q
        }
        None => crate::joint::ArmJointsDeg::default(),
    }
}
