//! A run that survives a fault: the Uno browns out on the run's first SET (its channels jump
//! to 0 and it prints READY), the bus halts with the pose unknown and the run faults; the
//! operator resumes the bus (`u`: drain, read back), the run takes the pose read back and, on
//! the next run key, surveys again and sorts the cube. The whole console path: the sort link
//! with the vision pipeline as its eyes, on the simulated camera's live frames.

use crate::support::config;
use crossbeam_channel::select;
use std::sync::Arc;
use std::time::{Duration, Instant};
use visarm::servo::{BusCommand, BusEvent, BusSettings, BusWorker, Gate, Synced};
use visarm::sim::backend::{SimOptions, SimRig};
use visarm::sim::firmware::{Fault, Faults};
use visarm::sim::render::Renderer;
use visarm::tui::action::SortKey;
use visarm::tui::console_run::ConsoleRun;

#[test]
fn a_browned_out_run_resumes_after_the_bus_is_resumed_and_sorts_the_cube() {
    let c = config();
    let sim = c.sim.as_ref().unwrap();
    let mut options = SimOptions::from_sim(sim);
    options.seed = 3;
    options.cube_count = 1;
    // 4 simulated seconds per wall second: the driver's reply margins hold on a loaded machine.
    options.time_scale = Some(0.25);
    options.faults = Faults::none().with(Fault::ResetDuringSet);
    let rig = SimRig::new(&c, &options).unwrap();
    let (clock, truth) = (rig.clock(), rig.truth());
    let camera = rig
        .camera(Arc::new(Renderer::new(&c).unwrap()), sim.render.clone(), 10)
        .unwrap();
    let worker =
        BusWorker::spawn(rig, BusSettings::from_config(&c), Gate::from_config(&c)).unwrap();
    let now = clock.clone();
    let mut link = ConsoleRun::new(&c, Arc::new(move || now.now_ms())).unwrap();
    let mut seen: Vec<BusEvent> = Vec::new();

    // One round of the console's loop; false once `done` holds.
    let pump = |link: &mut ConsoleRun,
                seen: &mut Vec<BusEvent>,
                what: &str,
                done: &dyn Fn(&ConsoleRun, &[BusEvent]) -> bool| {
        let give_up = Instant::now() + Duration::from_secs(180);
        while !done(link, seen) {
            assert!(
                Instant::now() < give_up,
                "waited for {what}; events: {seen:?}"
            );
            let commands = select! {
                recv(worker.events()) -> e => {
                    let e = e.unwrap();
                    let c = link.on_bus(&e);
                    seen.push(e);
                    c
                }
                recv(camera.frames()) -> f => link.on_frame(&f.unwrap()),
                default(Duration::from_millis(20)) => link.tick(),
            };
            for command in commands {
                assert!(worker.send(command));
            }
        }
    };
    let connected = |_: &ConsoleRun, seen: &[BusEvent]| {
        seen.iter().any(|e| matches!(e, BusEvent::Connected { .. }))
    };
    pump(&mut link, &mut seen, "the connect", &connected);
    for command in link.command(SortKey::Run) {
        assert!(worker.send(command));
    }
    let halted = |_: &ConsoleRun, seen: &[BusEvent]| {
        seen.iter().any(|e| {
            matches!(
                e,
                BusEvent::Fault {
                    pose_known: false,
                    ..
                }
            )
        })
    };
    pump(&mut link, &mut seen, "the brownout", &halted);
    let view = link.view().unwrap();
    assert!(view.state.starts_with("fault"), "{}", view.state);

    // u: the bus drains and reads the pose back; the run takes it and waits for the operator.
    assert!(worker.send(BusCommand::Resume));
    let resumed = |_: &ConsoleRun, seen: &[BusEvent]| {
        seen.iter().any(|e| {
            matches!(
                e,
                BusEvent::Connected {
                    how: Synced::Resumed,
                    ..
                }
            )
        })
    };
    pump(&mut link, &mut seen, "the resume", &resumed);
    let view = link.view().unwrap();
    assert_eq!(
        view.state, "paused",
        "the run waits for a key after the resume"
    );
    let next = view.next_action.unwrap_or_default();
    assert!(
        next.starts_with("go to the survey pose"),
        "it surveys again first: {next}"
    );
    let log: Vec<String> = link.take_log().into_iter().map(|(_, t)| t).collect();
    assert!(
        log.iter().any(|l| l.contains("surveys the board again")),
        "{log:?}"
    );

    // r: the run goes on and sorts the cube.
    for command in link.command(SortKey::Run) {
        assert!(worker.send(command));
    }
    let sorted = |_: &ConsoleRun, _: &[BusEvent]| truth.scene().world.score().correct == 1;
    pump(&mut link, &mut seen, "the cube in its bin", &sorted);
}
