//! The servo bus on its own thread: commands in, events out; a soft stop lands between
//! segments; the newest waiting move wins; a fault halts the bus until it is resumed; a device
//! that goes away is an I/O fault with the pose unknown.

use crate::support::{Device, PATIENCE, config};
use crossbeam_channel::RecvTimeoutError;
use visarm::servo::{
    BusCommand, BusError, BusEvent, BusSettings, BusWorker, FirmwareId, Gate, SerialTransport,
    Target,
};
use visarm::sim::backend::{SimOptions, SimRig};
use visarm::sim::firmware::{Fault, Faults};

fn sim_worker(time_scale: Option<f64>, faults: Faults) -> BusWorker {
    let c = config();
    let mut options = SimOptions::from_sim(c.sim.as_ref().unwrap());
    options.time_scale = time_scale;
    options.faults = faults;
    let rig = SimRig::new(&c, &options).unwrap();
    BusWorker::spawn(rig, BusSettings::from_config(&c), Gate::from_config(&c)).unwrap()
}

fn target(q: [f64; 5], g: f64) -> Target {
    Target {
        joints_deg: q,
        gripper_deg: Some(g),
    }
}

/// The next event, or a failure after a generous wait (never a speed claim).
fn next(worker: &BusWorker) -> BusEvent {
    match worker.events().recv_timeout(PATIENCE) {
        Ok(e) => e,
        Err(RecvTimeoutError::Timeout) => panic!("no bus event within {PATIENCE:?}"),
        Err(RecvTimeoutError::Disconnected) => panic!("the bus thread is gone"),
    }
}

/// Events up to and including the first one `last` accepts.
fn until(worker: &BusWorker, last: impl Fn(&BusEvent) -> bool) -> Vec<BusEvent> {
    let mut seen = Vec::new();
    loop {
        let e = next(worker);
        let done = last(&e);
        seen.push(e);
        if done {
            return seen;
        }
    }
}

/// Connected at the home pose, then the HELLO's answer: the simulator runs the original.
fn connected(worker: &BusWorker) {
    match next(worker) {
        BusEvent::Connected { pose, .. } => assert_eq!(pose, [0; 6]),
        other => panic!("expected Connected, got {other:?}"),
    }
    match next(worker) {
        BusEvent::Firmware { id } => assert_eq!(id, FirmwareId::Original),
        other => panic!("expected Firmware, got {other:?}"),
    }
}

#[test]
fn a_move_reports_each_segment_then_done() {
    let worker = sim_worker(None, Faults::none());
    connected(&worker);
    worker.send(BusCommand::Move {
        id: 1,
        target: target([60.0, 20.0, 0.0, 0.0, -10.0], 0.0),
    });
    let events = until(&worker, |e| matches!(e, BusEvent::MoveDone { .. }));
    let BusEvent::MoveStarted { id: 1, plan } = &events[0] else {
        panic!("{events:?}")
    };
    let segments: Vec<_> = events
        .iter()
        .filter_map(|e| match e {
            BusEvent::Segment {
                index, of, pose, ..
            } => Some((*index, *of, *pose)),
            _ => None,
        })
        .collect();
    assert_eq!(segments.len(), plan.segments().len());
    assert!(
        segments.len() > 1,
        "a 60 deg base move takes several segments"
    );
    for (i, (index, of, pose)) in segments.iter().enumerate() {
        assert_eq!((*index, *of), (i + 1, plan.segments().len()));
        assert_eq!(
            *pose,
            plan.segments()[i].servo_deg(),
            "read back after each"
        );
    }
    assert!(matches!(
        events.last(),
        Some(BusEvent::MoveDone { id: 1, pose }) if *pose == [60, 20, 0, 0, -10, 0]
    ));
    // Each segment is announced as it is written, before its reply: a log stamps the send.
    let order: Vec<(bool, usize, String)> = events
        .iter()
        .filter_map(|e| match e {
            BusEvent::Sending { index, line, .. } => Some((true, *index, line.clone())),
            BusEvent::Segment { index, line, .. } => Some((false, *index, line.clone())),
            _ => None,
        })
        .collect();
    let expected: Vec<(bool, usize, String)> = plan
        .segments()
        .iter()
        .enumerate()
        .flat_map(|(i, s)| [(true, i + 1, s.line()), (false, i + 1, s.line())])
        .collect();
    assert_eq!(order, expected);
}

#[test]
fn the_gate_refuses_before_anything_is_sent() {
    let worker = sim_worker(None, Faults::none());
    connected(&worker);
    worker.send(BusCommand::Move {
        id: 7,
        target: target([0.0, 85.0, 0.0, 0.0, 0.0], 0.0), // shoulder beyond its 80 deg limit
    });
    assert!(matches!(next(&worker), BusEvent::Refused { id: 7, .. }));
    worker.send(BusCommand::Get);
    assert!(matches!(next(&worker), BusEvent::Angles { pose, .. } if pose == [0; 6]));
}

#[test]
fn a_soft_stop_lands_at_the_next_segment_boundary() {
    // Live at 5x: a 2.5 s segment takes about 500 ms of wall time, long enough for a loaded
    // machine to see its first segment end and stop before the next one is done.
    let worker = sim_worker(Some(0.2), Faults::none());
    connected(&worker);
    worker.send(BusCommand::Move {
        id: 1,
        target: target([80.0, 40.0, 40.0, 0.0, -10.0], 0.0),
    });
    let BusEvent::MoveStarted { plan, .. } = next(&worker) else {
        panic!("expected MoveStarted")
    };
    assert!(plan.segments().len() >= 4, "{}", plan.segments().len());
    // Stop as soon as the first segment is done, and ask for another move meanwhile: it is
    // dropped with the stopped one.
    let first = until(&worker, |e| matches!(e, BusEvent::Segment { .. }));
    worker.stop();
    worker.send(BusCommand::Move {
        id: 2,
        target: target([0.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    let rest = until(&worker, |e| matches!(e, BusEvent::Stopped { .. }));
    let done: Vec<usize> = first
        .iter()
        .chain(&rest)
        .filter_map(|e| match e {
            BusEvent::Segment { index, .. } => Some(*index),
            _ => None,
        })
        .collect();
    // The segment in flight when the stop came may finish; nothing after it is sent.
    assert!(done.len() <= 2, "{done:?}");
    let BusEvent::Stopped { id: 1, pose } = rest.last().unwrap() else {
        panic!("{rest:?}")
    };
    assert_eq!(*pose, plan.segments()[done.len() - 1].servo_deg());
    worker.send(BusCommand::Get);
    let after = until(&worker, |e| matches!(e, BusEvent::Angles { .. }));
    assert!(
        after
            .iter()
            .all(|e| !matches!(e, BusEvent::MoveStarted { id: 2, .. })),
        "the move asked for during the stopped one never started: {after:?}"
    );
    // The stop is latched: a new move is held, nothing planned or sent.
    assert!(worker.latched());
    worker.send(BusCommand::Move {
        id: 3,
        target: target([10.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    assert!(matches!(
        until(&worker, |e| matches!(e, BusEvent::Held { .. })).last(),
        Some(BusEvent::Held { id: 3 })
    ));
    // Released: the next move runs to the end.
    assert!(worker.release());
    worker.send(BusCommand::Move {
        id: 4,
        target: target([10.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    let events = until(&worker, |e| {
        matches!(e, BusEvent::MoveDone { .. } | BusEvent::Stopped { .. })
    });
    assert!(matches!(
        events.last(),
        Some(BusEvent::MoveDone { id: 4, .. })
    ));
    assert!(!worker.latched());
}

#[test]
fn a_latched_stop_holds_every_move_on_the_wire_until_release() {
    let c = crate::support::config();
    let mut options = SimOptions::from_sim(c.sim.as_ref().unwrap());
    options.time_scale = Some(0.05);
    let rig = SimRig::new(&c, &options).unwrap();
    let wire = rig.wiretap();
    let worker =
        BusWorker::spawn(rig, BusSettings::from_config(&c), Gate::from_config(&c)).unwrap();
    connected(&worker);
    let before = wire.written_lines();
    // Idle stop, then moves from anyone: each is held.
    worker.stop();
    for id in 1..=3 {
        worker.send(BusCommand::Move {
            id,
            target: target([5.0 * id as f64, 0.0, 0.0, 0.0, 0.0], 0.0),
        });
    }
    let events = until(&worker, |e| matches!(e, BusEvent::Held { id: 3 }));
    let held: Vec<u64> = events
        .iter()
        .filter_map(|e| match e {
            BusEvent::Held { id } => Some(*id),
            _ => None,
        })
        .collect();
    assert_eq!(held, [1, 2, 3], "{events:?}");
    assert_eq!(wire.written_lines(), before, "nothing reached the firmware");
    // A move sent before the release is held; one sent after it runs.
    worker.send(BusCommand::Move {
        id: 4,
        target: target([5.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    assert!(worker.release());
    worker.send(BusCommand::Move {
        id: 5,
        target: target([5.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    let events = until(&worker, |e| matches!(e, BusEvent::MoveDone { .. }));
    assert!(
        events.iter().any(|e| matches!(e, BusEvent::Held { id: 4 })),
        "{events:?}"
    );
    assert!(matches!(
        events.last(),
        Some(BusEvent::MoveDone { id: 5, .. })
    ));
    let sent: Vec<String> = wire.written_lines()[before.len()..].to_vec();
    assert!(sent.iter().any(|l| l.starts_with("SET 5 ")), "{sent:?}");
}

#[test]
fn the_newest_waiting_move_wins() {
    // At 5x the first move takes about 400 ms of wall time: the two that follow it are sent
    // while it runs, even on a loaded machine.
    let worker = sim_worker(Some(0.2), Faults::none());
    connected(&worker);
    let jog = |id, base| {
        worker.send(BusCommand::Move {
            id,
            target: target([base, 0.0, 0.0, 0.0, 0.0], 0.0),
        });
    };
    jog(1, 40.0);
    assert!(matches!(next(&worker), BusEvent::MoveStarted { id: 1, .. }));
    jog(2, 42.0);
    jog(3, 44.0);
    let events = until(&worker, |e| matches!(e, BusEvent::MoveDone { id: 3, .. }));
    assert!(
        events
            .iter()
            .any(|e| matches!(e, BusEvent::Superseded { id: 2 })),
        "{events:?}"
    );
    assert!(
        !events
            .iter()
            .any(|e| matches!(e, BusEvent::MoveStarted { id: 2, .. })),
        "{events:?}"
    );
    assert!(matches!(
        events.last(),
        Some(BusEvent::MoveDone { pose, .. }) if pose[0] == 44
    ));
}

#[test]
fn a_reset_halts_the_bus_until_resumed() {
    let worker = sim_worker(None, Faults::none().with(Fault::ResetDuringSet));
    connected(&worker);
    worker.send(BusCommand::Move {
        id: 1,
        target: target([20.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    let events = until(&worker, |e| matches!(e, BusEvent::Fault { .. }));
    let Some(BusEvent::Fault {
        id: Some(1),
        error: BusError::Reset(_),
        pose_known: false,
    }) = events.last()
    else {
        panic!("{events:?}")
    };
    // Halted: a move is refused by the bus without a byte sent.
    worker.send(BusCommand::Move {
        id: 2,
        target: target([20.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    assert!(matches!(
        next(&worker),
        BusEvent::Refused { id: 2, .. }
            | BusEvent::Fault {
                error: BusError::Halted(_),
                ..
            }
    ));
    worker.send(BusCommand::Resume);
    assert!(matches!(next(&worker), BusEvent::Connected { pose, .. } if pose == [0; 6]));
    worker.send(BusCommand::Move {
        id: 3,
        target: target([20.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    let events = until(&worker, |e| {
        matches!(e, BusEvent::MoveDone { .. } | BusEvent::Fault { .. })
    });
    assert!(
        matches!(events.last(), Some(BusEvent::MoveDone { id: 3, .. })),
        "{events:?}"
    );
}

#[test]
fn a_device_that_goes_away_is_an_io_fault_with_the_pose_unknown() {
    let mut dev = Device::spawn(0.05, &[]);
    let c = config();
    let t = SerialTransport::from_config(&dev.path, &c.serial).unwrap();
    let worker = BusWorker::spawn(
        t,
        BusSettings::from_config(&c).with_time_scale(dev.time_scale),
        Gate::from_config(&c),
    )
    .unwrap();
    connected(&worker);
    dev.kill();
    worker.send(BusCommand::Move {
        id: 1,
        target: target([30.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    });
    let events = until(&worker, |e| matches!(e, BusEvent::Fault { .. }));
    let Some(BusEvent::Fault {
        error, pose_known, ..
    }) = events.last()
    else {
        panic!("{events:?}")
    };
    assert!(!pose_known, "{error}");
    // A pty whose other end closed: the read fails (EIO) or nothing ever answers.
    assert!(
        matches!(error, BusError::Io(_) | BusError::TimedOut { .. }),
        "{error:?}"
    );
}

#[test]
fn a_new_gate_plans_the_next_move_with_its_offsets() {
    let worker = sim_worker(None, Faults::none());
    connected(&worker);
    let mut tuned = config();
    tuned.joints.base.offset_deg = 5.0;
    worker.send(BusCommand::SetGate(Box::new(Gate::from_config(&tuned))));
    worker.send(BusCommand::Move {
        id: 1,
        target: target([10.0, 0.0, 0.0, 0.0, -10.0], 0.0),
    });
    let events = until(&worker, |e| matches!(e, BusEvent::MoveDone { .. }));
    let Some(BusEvent::MoveDone { pose, .. }) = events.last() else {
        panic!("{events:?}")
    };
    // servo = joint + offset: base 10 deg with offset 5 is servo 15 (channel 0).
    assert_eq!(pose[0], 15, "{events:?}");
}

/// The log names a waiting command in a few words: a new gate is "the new offsets", never its
/// whole joint table (it reached the console's Log panel as a screenful of Debug text).
#[test]
fn a_command_is_named_in_a_few_words() {
    let gate = BusCommand::SetGate(Box::new(Gate::from_config(&config())));
    assert_eq!(gate.to_string(), "the new offsets");
    let jog = BusCommand::Move {
        id: 7,
        target: target([1.0, 0.0, 0.0, 0.0, 0.0], 0.0),
    };
    assert_eq!(jog.to_string(), "move #7");
}
