//! The soft stop at the motion edge: pressed in every state of a live sort run (a move in
//! flight, the settle, a look, the grasp check, between cubes), the simulated firmware
//! receives no byte until the release, whoever asks for a move meanwhile; after the release
//! the run goes on only on a step or run, resends the interrupted move and sorts the cube.
//!
//! Checked on the lines the device received (the simulator's wiretap), not on the console's
//! own log.

use crate::perfect_eyes::PerfectEyes;
use crate::support::config;
use crossbeam_channel::RecvTimeoutError;
use std::time::{Duration, Instant};
use visarm::camera::Frame;
use visarm::servo::{BusCommand, BusEvent, BusSettings, BusWorker, Gate, Target};
use visarm::sim::backend::{SimOptions, SimRig, Truth, Wiretap};
use visarm::sim::clock::SimClock;
use visarm::sort::live::{LiveRun, RunCommand};
use visarm::sort::{Action, Engine, EngineState, MotionStyle};

struct Rig {
    worker: BusWorker,
    clock: SimClock,
    truth: Truth,
    wire: Wiretap,
    run: LiveRun,
    /// Every bus event seen, in order.
    seen: Vec<BusEvent>,
}

fn rig() -> Rig {
    let c = config();
    let mut options = SimOptions::from_sim(c.sim.as_ref().unwrap());
    options.seed = 3;
    options.cube_count = 1;
    options.time_scale = Some(0.1);
    let sim = SimRig::new(&c, &options).unwrap();
    let (clock, truth, wire) = (sim.clock(), sim.truth(), sim.wiretap());
    let worker =
        BusWorker::spawn(sim, BusSettings::from_config(&c), Gate::from_config(&c)).unwrap();
    match worker.events().recv_timeout(Duration::from_secs(30)) {
        Ok(BusEvent::Connected { .. }) => {}
        other => panic!("{other:?}"),
    }
    let eyes = PerfectEyes {
        truth: truth.clone(),
        size_mm: c.vision.cube_size_mm,
    };
    let engine = Engine::new(&c, MotionStyle::Planned, None);
    Rig {
        worker,
        clock,
        truth,
        wire,
        run: LiveRun::new(engine, Box::new(eyes), [0.0; 5], 0.0),
        seen: Vec::new(),
    }
}

impl Rig {
    fn send(&self, commands: Vec<BusCommand>) {
        for c in commands {
            assert!(self.worker.send(c));
        }
    }

    /// One round of what the console's loop does: a bus event, a frame, a tick.
    fn pump_once(&mut self) {
        let now = self.clock.now_ms();
        let mut commands = match self.worker.events().recv_timeout(Duration::from_millis(2)) {
            Ok(e) => {
                let c = self.run.on_bus_event(&e, now);
                self.seen.push(e);
                c
            }
            Err(RecvTimeoutError::Timeout) => Vec::new(),
            Err(RecvTimeoutError::Disconnected) => panic!("bus gone"),
        };
        let frame = Frame {
            width_px: 1,
            height_px: 1,
            bgr: vec![0; 3],
            seq: 0,
            timestamp_ms: now,
        };
        commands.extend(self.run.on_frame(&frame, now));
        commands.extend(self.run.tick(now));
        self.send(commands);
    }

    fn pump_until(&mut self, what: &str, mut done: impl FnMut(&Rig) -> bool) {
        let give_up = Instant::now() + Duration::from_secs(120);
        while !done(self) {
            assert!(
                Instant::now() < give_up,
                "waited for {what}: {}",
                self.run.state_label()
            );
            self.pump_once();
        }
    }

    /// Pumps for `sim_ms` of simulated time.
    fn pump_for(&mut self, sim_ms: u64) {
        let until = self.clock.now_ms() + sim_ms;
        self.pump_until("time to pass", |r| r.clock.now_ms() >= until);
    }

    /// What the console does on Space: latch the stop at the bus, pause the run.
    fn space(&mut self) {
        self.worker.stop();
        let commands = self.run.command(RunCommand::Pause, self.clock.now_ms());
        assert!(commands.is_empty(), "a pause sends nothing: {commands:?}");
    }

    fn received(&self) -> Vec<String> {
        self.wire.written_lines()
    }
}

fn is_move(a: Option<&Action>) -> bool {
    matches!(a, Some(Action::Move { .. }))
}

/// Runs the one-cube sort until `at` holds, presses Space, lets the arm come to rest, then
/// checks that nothing reaches the device — though the run is asked to step, to run, and a
/// jog is sent — until the release; then the run resumes and sorts the cube.
fn stop_while(state: &str, at: impl FnMut(&Rig) -> bool) {
    let mut r = rig();
    let commands = r.run.command(RunCommand::Run, r.clock.now_ms());
    r.send(commands);
    r.pump_until(state, at);
    r.space();
    // The segment in flight may finish (the firmware cannot be interrupted mid-SET).
    r.pump_until("the arm to come to rest", |r| !r.run.busy());
    r.pump_for(500);
    let at_rest = r.received();

    // Nobody gets a move out while latched: not the run's step, nor its run, nor a jog.
    let commands = r.run.command(RunCommand::Step, r.clock.now_ms());
    r.send(commands);
    r.pump_for(300);
    let commands = r.run.command(RunCommand::Run, r.clock.now_ms());
    r.send(commands);
    r.pump_for(300);
    r.send(vec![BusCommand::Move {
        id: 1,
        target: Target {
            joints_deg: [10.0, 0.0, 0.0, 0.0, 0.0],
            gripper_deg: None,
        },
    }]);
    r.pump_until("the jog to be held", |r| {
        r.seen.iter().any(|e| matches!(e, BusEvent::Held { id: 1 }))
    });
    r.pump_for(3_000);
    assert_eq!(
        r.received(),
        at_rest,
        "{state}: the device received bytes while the stop was latched"
    );
    assert_eq!(*r.run.engine().state(), EngineState::Running, "{state}");
    assert!(!r.run.busy(), "{state}: the run waits for the operator");

    // Released: still nothing until the operator steps or runs.
    assert!(r.worker.release());
    r.pump_for(1_000);
    assert_eq!(
        r.received(),
        at_rest,
        "{state}: the release alone moves nothing"
    );
    let commands = r.run.command(RunCommand::Run, r.clock.now_ms());
    r.send(commands);
    r.pump_until("the run to end", |r| {
        *r.run.engine().state() != EngineState::Running
    });
    assert_eq!(*r.run.engine().state(), EngineState::Finished, "{state}");
    assert!(r.received().len() > at_rest.len());
    assert_eq!(
        r.truth.scene().world.score().correct,
        1,
        "{state}: the resumed run sorts the cube"
    );
}

#[test]
fn space_during_a_move_holds_everything_until_release() {
    stop_while("a move in flight", |r| {
        r.run.busy() && is_move(r.run.next_action()) && r.received().len() >= 2
    });
}

#[test]
fn space_during_the_settle_holds_everything_until_release() {
    stop_while("the settle", |r| {
        r.run.busy() && matches!(r.run.next_action(), Some(Action::Wait { .. }))
    });
}

#[test]
fn space_during_a_look_holds_everything_until_release() {
    stop_while("a look", |r| {
        r.run.busy() && matches!(r.run.next_action(), Some(Action::Look))
    });
}

#[test]
fn space_during_the_grasp_check_holds_everything_until_release() {
    stop_while("the grasp check", |r| {
        r.run.busy() && matches!(r.run.next_action(), Some(Action::CheckGrasp { .. }))
    });
}

#[test]
fn space_between_cubes_holds_everything_until_release() {
    // The cube is in its bin; the run goes back to look for more.
    stop_while("between cubes", |r| {
        r.truth.scene().world.score().correct == 1 && is_move(r.run.next_action())
    });
}
