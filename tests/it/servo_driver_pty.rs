//! The driver (`ServoBus` over `SerialTransport`) against the simulated device on a pty:
//! connect without moving, stop between segments of a long move, reset then resume, reconnect.

use crate::support::*;
use std::time::Instant;
use visarm::servo::{BusError, BusSettings, Gate, SerialTransport, ServoBus, Target};

fn open_bus(dev: &Device) -> ServoBus<SerialTransport> {
    let c = config();
    let t = SerialTransport::from_config(&dev.path, &c.serial).unwrap();
    ServoBus::open(
        t,
        BusSettings::from_config(&c).with_time_scale(dev.time_scale),
    )
    .unwrap()
}

fn target(q: [f64; 5], g: f64) -> Target {
    Target {
        joints_deg: q,
        gripper_deg: Some(g),
    }
}

#[test]
fn connect_syncs_with_get_and_moves_nothing() {
    let dev = Device::spawn(0.05, &[]);
    let bus = open_bus(&dev);
    assert!(
        bus.banner_seen(),
        "the board reset on open and printed its banner"
    );
    assert_eq!(bus.pose(), Some([0; 6]));
    drop(bus);
    dev.assert_received(&["GET", "HELLO"]);
}

#[test]
fn move_reads_back_every_segment_over_the_pty() {
    let dev = Device::spawn(0.05, &[]);
    let mut bus = open_bus(&dev);
    let gate = Gate::from_config(&config());
    let plan = gate
        .plan(
            &target([-60.0, 45.0, 30.0, -20.0, -10.0], 20.0),
            bus.pose().as_ref(),
        )
        .unwrap();
    let report = bus.move_to(&plan).unwrap();
    assert!(report.completed);
    assert_eq!(report.pose, [-60, 45, 30, -20, -10, 20]);
    assert_eq!(bus.get().unwrap(), [-60.0, 45.0, 30.0, -20.0, -10.0, 20.0]);
}

#[test]
fn stop_during_a_long_move_lands_between_segments() {
    let dev = Device::spawn(0.05, &[]);
    let mut bus = open_bus(&dev);
    let gate = Gate::from_config(&config());
    let plan = gate
        .plan(
            &target([90.0, -80.0, 90.0, 90.0, 90.0], 35.0),
            bus.pose().as_ref(),
        )
        .unwrap();
    assert!(plan.segments().len() >= 6, "{}", plan.segments().len());
    let stop = bus.stop_handle();
    let mover = std::thread::spawn(move || {
        let r = bus.move_to(&plan);
        (r, bus, plan)
    });
    dev.wait_log("the first SET", |l| {
        l.iter().any(|s| s.starts_with("rx: SET"))
    });
    let asked = Instant::now();
    stop.request_stop();
    let (report, bus, plan) = mover.join().unwrap();
    let latency = asked.elapsed();
    let report = report.unwrap();
    assert!(report.stopped && !report.completed);
    assert!(
        report.sent.len() < plan.segments().len(),
        "stopped early: {} of {}",
        report.sent.len(),
        plan.segments().len()
    );
    // The pose is the last finished segment, read back: known, and the bus takes commands.
    assert_eq!(Some(report.pose), bus.pose());
    assert_eq!(
        plan.segments()[report.sent.len() - 1].servo_deg(),
        report.pose
    );
    eprintln!(
        "stop: {} of {} segments ran, returned {latency:?} after the request; worst case {} ms at real time",
        report.sent.len(),
        plan.segments().len(),
        plan.worst_stop_latency_ms()
    );
}

#[test]
fn after_a_reset_nothing_is_sent_until_resume() {
    let dev = Device::spawn(0.05, &["--faults", "reset-during-set"]);
    let mut bus = open_bus(&dev);
    let gate = Gate::from_config(&config());
    let plan = gate
        .plan(
            &target([20.0, 0.0, 0.0, 0.0, 0.0], 0.0),
            bus.pose().as_ref(),
        )
        .unwrap();
    let e = bus.move_to(&plan).unwrap_err();
    assert!(matches!(e, BusError::Reset(_)), "{e}");
    assert_eq!(bus.pose(), None);
    assert!(
        gate.plan(
            &target([20.0, 0.0, 0.0, 0.0, 0.0], 0.0),
            bus.pose().as_ref()
        )
        .is_err()
    );
    assert!(matches!(bus.get(), Err(BusError::Halted(_))));
    // Resuming syncs with a GET: whatever the driver sent before it has reached the device.
    assert_eq!(bus.resume().unwrap(), [0; 6]);
    dev.assert_received_before(&["GET", "HELLO", "SET 20 0 0 0 0 0", "GET"], "GET");
    let plan = gate
        .plan(
            &target([20.0, 0.0, 0.0, 0.0, 0.0], 0.0),
            bus.pose().as_ref(),
        )
        .unwrap();
    assert!(bus.move_to(&plan).unwrap().completed);
}

#[test]
fn reconnect_reopens_the_port_and_resyncs() {
    let dev = Device::spawn(0.05, &[]);
    let mut bus = open_bus(&dev);
    let gate = Gate::from_config(&config());
    let plan = gate
        .plan(
            &target([15.0, 0.0, 0.0, 0.0, 0.0], 0.0),
            bus.pose().as_ref(),
        )
        .unwrap();
    bus.move_to(&plan).unwrap();
    assert_eq!(bus.pose(), Some([15, 0, 0, 0, 0, 0]));
    assert_eq!(
        bus.reconnect().unwrap(),
        [0; 6],
        "the Uno resets on open: every channel back to 0"
    );
    assert!(bus.banner_seen());
    let opens = dev.wait_log("two opens", |l| {
        l.iter().filter(|s| s.contains("port opened")).count() >= 2
    });
    assert!(opens.iter().any(|s| s.contains("port closed")));
    let plan = gate
        .plan(&target([5.0, 0.0, 0.0, 0.0, 0.0], 0.0), bus.pose().as_ref())
        .unwrap();
    assert!(bus.move_to(&plan).unwrap().completed);
}

#[test]
fn a_silent_device_is_found_within_the_deadline() {
    let dev = Device::spawn(0.05, &["--faults", "silent"]);
    let c = config();
    let t = SerialTransport::from_config(&dev.path, &c.serial).unwrap();
    let e = ServoBus::open(t, BusSettings::from_config(&c).with_time_scale(0.05))
        .err()
        .unwrap();
    assert!(matches!(e, BusError::TimedOut { .. }), "{e}");
}

#[test]
fn a_long_segment_at_real_time_gets_a_deadline_from_the_model() {
    // One 2499 ms SET at real time: longer than the 1500 ms reply margin, so a fixed time-out
    // would fire; the deadline from the timing model (motion + margin) does not.
    let dev = Device::spawn(1.0, &[]);
    let mut bus = open_bus(&dev);
    let gate = Gate::from_config(&config());
    let plan = gate
        .plan(
            &target([25.0, 0.0, 20.0, 0.0, 0.0], 0.0),
            bus.pose().as_ref(),
        )
        .unwrap();
    assert_eq!(plan.segment_ms(), &[2499]);
    assert!(plan.segment_ms()[0] > config().serial.reply_margin_ms);
    let start = Instant::now();
    let report = bus.move_to(&plan).unwrap();
    assert!(report.completed);
    // Never sooner than the model, within the device clock's 1 ms resolution.
    assert!(start.elapsed().as_millis() >= 2497, "{:?}", start.elapsed());
}
