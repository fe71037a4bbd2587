//! The headless sort loop shared by the simulator and a real rig: carries out the engine's
//! actions, charges the firmware's own time for the moves that were sent, and records the
//! session. A recording that fails (a full disk) stops recording, never the run: the report
//! still comes, and says why the recording stopped.

use crate::record::{RecordError, Recorder, RecordingTransport};
use crate::servo::{Gate, ServoBus, Target, Transport};
use crate::sort::run::{RunRig, execute};
use crate::sort::{Action, Engine, EngineState, Outcome, Perception};

/// A run never needs more actions than this (a guard against a planning loop).
const MAX_ACTIONS: usize = 20_000;

/// What the loop measured besides what the engine knows.
#[derive(Debug, Default)]
pub(super) struct Driven {
    /// The firmware's own time for the moves sent, each as one `SET` (on ours, as its one
    /// timed `MOVE`), ms.
    pub firmware_limit_ms: u64,
    /// Why the recording stopped, if it did (the run went on without it).
    pub record_error: Option<RecordError>,
}

/// Carries out the engine's actions on `rig` until it finishes, faults or is stopped; each
/// action with its outcome goes to `observe` (the run report's audit), the recording gets every
/// step while it works.
pub(super) fn drive<R, L>(
    engine: &mut Engine,
    rig: &mut R,
    gate: &Gate,
    eyes: &mut crate::sort::eyes::VisionEyes,
    mut recorder: Option<&mut Recorder>,
    observe: &mut dyn FnMut(&Action, &Outcome),
) -> Driven
where
    R: RunRig<Link = RecordingTransport<L>>,
    L: Transport,
{
    engine.plan_for(rig.bus().firmware());
    let (mut commanded, mut gripper) = engine_start(engine, rig.bus(), gate);
    let mut driven = Driven::default();
    for _ in 0..MAX_ACTIONS {
        let Some(action) = engine.next().cloned() else {
            break;
        };
        let charge = firmware_ms(gate, rig.bus(), &action, commanded, gripper);
        let outcome = execute(rig, gate, eyes, &action, &commanded);
        observe(&action, &outcome);
        if let (
            Outcome::Moved,
            Action::Move {
                joints_deg,
                gripper_deg,
                ..
            },
        ) = (&outcome, &action)
        {
            driven.firmware_limit_ms += charge;
            commanded = *joints_deg;
            gripper = *gripper_deg;
        }
        // Taken every step, recording or not, so the transcript never piles up in memory.
        let lines = rig.bus().transport_mut().take_lines();
        let frame = eyes.take_last_frame();
        if let Some(r) = recorder.as_deref_mut()
            && let Err(e) = record_step(r, frame, commanded, &lines, &action, &outcome)
        {
            driven.record_error = Some(e);
            recorder = None;
        }
        engine.feed(outcome);
        if *engine.state() != EngineState::Running {
            break;
        }
    }
    driven
}

/// The firmware's own time for `action` if it is a move the gate would send `SET`s for from
/// the bus's pose, ms; a move to where the arm already is (a relax to the same angle) sends
/// nothing and costs nothing.
fn firmware_ms<T: Transport>(
    gate: &Gate,
    bus: &ServoBus<T>,
    action: &Action,
    commanded: [f64; 5],
    gripper: f64,
) -> u64 {
    let Action::Move {
        joints_deg,
        gripper_deg,
        ..
    } = action
    else {
        return 0;
    };
    let target = |joints_deg, gripper_deg| Target {
        joints_deg,
        gripper_deg: Some(gripper_deg),
    };
    let to = target(*joints_deg, *gripper_deg);
    match gate.plan(&to, bus.pose().as_ref()) {
        // Our firmware's own time is the timed move's: the slowest channel, all at once.
        Ok(plan) if bus.firmware().is_visarm() => {
            let here = bus
                .last_angles()
                .map(|a| a.map(|x| (x * 10.0).round() as i32));
            if here == Some(plan.timed().tenths()) {
                0
            } else {
                plan.timed().ms()
            }
        }
        Ok(plan) if !plan.is_empty() => gate
            .one_set_ms(&target(commanded, gripper), &to)
            .unwrap_or(0),
        _ => 0,
    }
}

/// One step into the recording: the frame looked at (survey and grasp-check frames are both
/// read for the board), the serial lines, the action and its outcome.
fn record_step(
    r: &mut Recorder,
    frame: Option<(crate::camera::Frame, Vec<crate::record::RecordedDetection>)>,
    commanded: [f64; 5],
    lines: &[crate::record::TranscriptLine],
    action: &Action,
    outcome: &Outcome,
) -> Result<(), RecordError> {
    if let Some((frame, detections)) = frame {
        r.frame(&frame, commanded, detections)?;
    }
    r.transcript(lines)?;
    r.event(action.to_string(), outcome.to_string())
}

/// The engine starts from the pose the bus read on connect (joints, gripper).
fn engine_start<T: Transport>(
    engine: &mut Engine,
    bus: &ServoBus<T>,
    gate: &Gate,
) -> ([f64; 5], f64) {
    let servo = bus.last_angles().unwrap_or([0.0; 6]);
    let (q, gripper) = gate.map().joints_from_servos(&servo);
    engine.set_pose(q, gripper);
    (q, gripper)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::backend::{SimOptions, SimRig};
    use crate::sort::Purpose;

    fn move_to(joints_deg: [f64; 5], gripper_deg: f64) -> Action {
        Action::Move {
            joints_deg,
            gripper_deg,
            purpose: Purpose::Release,
            tool_mm: [0.0; 3],
            candidate: None,
        }
    }

    #[test]
    fn only_a_move_that_sends_a_set_is_charged() {
        let config = crate::config::shipped();
        let sim = config.sim.as_ref().unwrap();
        let rig = SimRig::new(&config, &SimOptions::from_sim(sim)).unwrap();
        let bus = ServoBus::open(rig, crate::servo::BusSettings::from_config(&config)).unwrap();
        let gate = Gate::from_config(&config);
        let servo = bus.last_angles().unwrap();
        let (q, g) = gate.map().joints_from_servos(&servo);
        // Already there (a relax to the angle the jaws hold): no SET, no time.
        assert_eq!(firmware_ms(&gate, &bus, &move_to(q, g), q, g), 0);
        let mut there = q;
        there[0] += 10.0;
        let to = move_to(there, g);
        let one_set = |from: [f64; 5]| {
            let t = |joints_deg| Target {
                joints_deg,
                gripper_deg: Some(g),
            };
            gate.one_set_ms(&t(from), &t(there)).unwrap()
        };
        assert_eq!(firmware_ms(&gate, &bus, &to, q, g), one_set(q));
        assert!(one_set(q) > 0);
    }
}
