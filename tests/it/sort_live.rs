//! The event-driven sort run the console uses: engine actions over the bus thread, waits on the
//! live simulator's clock, looks on frames taken after the arm settled; stepped one action at a
//! time or run to the end.

use crate::perfect_eyes::PerfectEyes;
use crate::support::config;
use crossbeam_channel::RecvTimeoutError;
use std::time::{Duration, Instant};
use visarm::camera::Frame;
use visarm::servo::{BusCommand, BusEvent, BusSettings, BusWorker, Gate};
use visarm::sim::backend::{SimOptions, SimRig, Truth};
use visarm::sim::clock::SimClock;
use visarm::sort::live::{LiveRun, RunCommand};
use visarm::sort::{Engine, EngineState, MotionStyle};

struct Setup {
    worker: BusWorker,
    clock: SimClock,
    truth: Truth,
    run: LiveRun,
    /// `pick.settle_ms`: the pause before a look, simulated ms.
    settle_ms: u64,
}

fn setup(cubes: usize) -> Setup {
    let c = config();
    let mut options = SimOptions::from_sim(c.sim.as_ref().unwrap());
    options.seed = 3;
    options.cube_count = cubes;
    // 10 simulated seconds per wall second: faster, and a loaded debug build misses the
    // driver's reply margin (1.5 simulated s) on the live clock.
    options.time_scale = Some(0.1);
    let rig = SimRig::new(&c, &options).unwrap();
    let (clock, truth) = (rig.clock(), rig.truth());
    let worker =
        BusWorker::spawn(rig, BusSettings::from_config(&c), Gate::from_config(&c)).unwrap();
    match worker.events().recv_timeout(Duration::from_secs(30)) {
        Ok(BusEvent::Connected { .. }) => {}
        other => panic!("{other:?}"),
    }
    let eyes = PerfectEyes {
        truth: truth.clone(),
        size_mm: c.vision.cube_size_mm,
    };
    let engine = Engine::new(&c, MotionStyle::Planned, None);
    let run = LiveRun::new(engine, Box::new(eyes), [0.0; 5], 0.0);
    Setup {
        worker,
        clock,
        truth,
        run,
        settle_ms: c.pick.settle_ms,
    }
}

impl Setup {
    fn send(&self, commands: Vec<BusCommand>) {
        for c in commands {
            assert!(self.worker.send(c));
        }
    }

    /// Feeds bus events, frames (one per loop, stamped with the clock) and ticks until `done`.
    fn pump(&mut self, mut done: impl FnMut(&LiveRun) -> bool) {
        let give_up = Instant::now() + Duration::from_secs(120);
        while !done(&self.run) {
            assert!(Instant::now() < give_up, "{}", self.run.state_label());
            let commands = self.feed_once();
            self.send(commands);
        }
    }

    /// Feeds the run as [`Setup::pump`] does for `span_ms` of simulated time, sending nothing;
    /// returns every command it asked for.
    fn idle_for(&mut self, span_ms: u64) -> Vec<BusCommand> {
        let end = self.clock.now_ms() + span_ms;
        let give_up = Instant::now() + Duration::from_secs(120);
        let mut asked = Vec::new();
        while self.clock.now_ms() < end {
            assert!(Instant::now() < give_up, "the simulated clock stands still");
            asked.extend(self.feed_once());
        }
        asked
    }

    /// One bus event (if one comes within 2 ms), one frame and one tick; what the run asks.
    fn feed_once(&mut self) -> Vec<BusCommand> {
        let now = self.clock.now_ms();
        let mut commands = match self.worker.events().recv_timeout(Duration::from_millis(2)) {
            Ok(e) => self.run.on_bus_event(&e, now),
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
        commands
    }
}

#[test]
fn one_step_is_one_action() {
    let mut s = setup(1);
    assert_eq!(s.run.state_label(), "paused");
    let first = s.run.next_action().cloned().unwrap();
    let commands = s.run.command(RunCommand::Step, s.clock.now_ms());
    assert!(
        matches!(commands.as_slice(), [BusCommand::Move { .. }]),
        "{commands:?}"
    );
    s.send(commands);
    assert!(s.run.busy());
    s.pump(|r| !r.busy());
    // The first action is done, the next one is waiting for a step.
    assert_ne!(s.run.next_action(), Some(&first));
    assert_eq!(s.run.state_label(), "waiting for a step");
    // Fed events, frames and ticks for longer than the settle before a look, it asks for
    // nothing and starts nothing.
    let span_ms = 2 * s.settle_ms + 1000;
    let asked = s.idle_for(span_ms);
    assert!(asked.is_empty(), "nothing starts without a step: {asked:?}");
    assert!(!s.run.busy());
    assert_eq!(s.run.state_label(), "waiting for a step");
}

#[test]
fn run_mode_sorts_the_cubes_to_the_end() {
    let mut s = setup(2);
    let commands = s.run.command(RunCommand::Run, s.clock.now_ms());
    s.send(commands);
    s.pump(|r| *r.engine().state() != EngineState::Running);
    assert_eq!(*s.run.engine().state(), EngineState::Finished);
    assert_eq!(s.truth.scene().world.score().correct, 2);
    // The run's end is logged in one line: what was sorted, the attempts, the time.
    let log = s.run.take_log();
    let summary: Vec<&str> = log
        .iter()
        .map(|l| l.text.as_str())
        .filter(|t| t.starts_with("run finished: "))
        .collect();
    assert_eq!(summary.len(), 1, "{log:?}");
    assert!(
        summary[0].starts_with("run finished: 2 of 2 cube(s) sorted, 2 pick attempt(s), "),
        "{}",
        summary[0]
    );
}

#[test]
fn pause_lets_the_action_in_flight_finish_and_starts_nothing_new() {
    let mut s = setup(1);
    let commands = s.run.command(RunCommand::Run, s.clock.now_ms());
    s.send(commands);
    assert!(
        s.run
            .command(RunCommand::Pause, s.clock.now_ms())
            .is_empty()
    );
    s.pump(|r| !r.busy());
    assert_eq!(s.run.state_label(), "paused");
    assert_eq!(*s.run.engine().state(), EngineState::Running);
}
