//! The console's host side of our firmware over a pty (`visarm sim device --pty --firmware
//! visarm`), checked on the lines the device received: `HELLO` on connect unless the config
//! says `[firmware] protocol = "original"`, the original firmware keeping its `SET`s, one timed `MOVE` in
//! tenths within the speed and acceleration limits, and a soft stop through the bus thread
//! that sends `STOP` and halts mid-move.

use crate::support::*;
use std::time::Duration;
use visarm::servo::timed::fastest_s;
use visarm::servo::{BusCommand, BusEvent, BusSettings, BusWorker, Gate, SerialTransport, Target};

/// The shipped config with `[firmware] protocol = "original"` (never a HELLO), in a file of its
/// own.
fn original_config() -> (tempfile::TempDir, String) {
    let text = std::fs::read_to_string(CONFIG).unwrap();
    let changed = text.replacen("protocol = \"detect\"", "protocol = \"original\"", 1);
    assert_ne!(text, changed, "the shipped config names the protocol");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("visarm.toml");
    std::fs::write(&path, changed).unwrap();
    (dir, path.display().to_string())
}

fn json(o: &std::process::Output) -> serde_json::Value {
    serde_json::from_str(stdout(o).trim()).unwrap_or_else(|e| panic!("{e}: {}", stdout(o)))
}

#[test]
fn get_json_names_the_firmware_and_hello_goes_out_unless_told_not_to() {
    let ours = Device::spawn(0.1, &["--firmware", "visarm"]);
    let o = ours.arm(&["get", "--json"]);
    ours.assert_success(&o);
    assert_eq!(json(&o)["firmware"], "visarm 0.1.0");
    ours.assert_received(&["GET", "HELLO"]);

    let original = Device::spawn(0.1, &["--firmware", "original"]);
    let o = original.arm(&["get", "--json"]);
    original.assert_success(&o);
    assert_eq!(json(&o)["firmware"], "original");
    original.assert_received(&["GET", "HELLO"]);

    // protocol = "original" never asks: the bytes of before, even to our firmware.
    let (_dir, original_only) = original_config();
    let quiet = Device::spawn(0.1, &["--firmware", "visarm"]);
    let o = quiet.arm_with(&original_only, &["get", "--json"]);
    quiet.assert_success(&o);
    assert_eq!(json(&o)["firmware"], "original");
    quiet.assert_received(&["GET"]);
}

#[test]
fn a_set_on_ours_is_one_timed_move_within_the_limits_on_the_wire() {
    let c = config();
    let dev = Device::spawn(0.1, &["--firmware", "visarm"]);
    let o = dev.arm(&[
        "set",
        "--joints",
        "40,-20,10,5,-10",
        "--gripper",
        "closed",
        "--json",
    ]);
    dev.assert_success(&o);
    assert_eq!(json(&o)["completed"], true);
    std::thread::sleep(Duration::from_millis(200));
    let rx = dev.received();
    assert_eq!(
        rx.get(..2),
        Some(&["GET".to_string(), "HELLO".to_string()][..])
    );
    let moves: Vec<&String> = rx.iter().filter(|l| l.starts_with("MOVE ")).collect();
    assert_eq!(moves.len(), 1, "{rx:?}");
    assert!(
        rx.iter()
            .all(|l| l == "GET" || l == "HELLO" || l.starts_with("MOVE ")),
        "{rx:?}"
    );
    let words: Vec<f64> = moves[0][5..]
        .split(' ')
        .map(|w| w.parse().unwrap())
        .collect();
    let (ms, targets) = (words[0], &words[1..]);
    assert_eq!(targets.len(), 6);
    let gate = Gate::from_config(&c);
    for (ch, t) in targets.iter().enumerate() {
        let (lo, hi) = gate.servo_range(visarm::servo::codec::Channel::new(ch as u8).unwrap());
        assert!(
            *t >= f64::from(lo) - 1.0 && *t <= f64::from(hi) + 1.0,
            "{ch}: {t}"
        );
        // From the boot pose 0: the duration asked lets no channel go faster than allowed.
        let need = fastest_s(
            t.abs(),
            f64::from(c.firmware.speed_deg_per_s[ch]),
            f64::from(c.firmware.accel_deg_per_s2[ch]),
        );
        assert!(
            ms >= need * 1000.0,
            "channel {ch}: {ms} ms asked, needs {need} s"
        );
        assert!(
            f64::from(c.firmware.speed_deg_per_s[ch])
                <= c.sim.as_ref().unwrap().arm.servo_speed_deg_per_s
        );
    }
    // Keep-alives fed the dead-man (every 100 ms of device time).
    let gets = rx.iter().filter(|l| *l == "GET").count();
    assert!(
        gets as f64 >= ms / 100.0 - 1.0,
        "{gets} GETs for a {ms} ms move"
    );
}

#[test]
fn a_soft_stop_through_the_bus_thread_sends_stop_and_halts_mid_move() {
    let c = config();
    let dev = Device::spawn(1.0, &["--firmware", "visarm"]);
    let t = SerialTransport::from_config(&dev.path, &c.serial).unwrap();
    let worker = BusWorker::spawn(t, BusSettings::from_config(&c), Gate::from_config(&c)).unwrap();
    let next = || worker.events().recv_timeout(PATIENCE).expect("a bus event");
    assert!(matches!(next(), BusEvent::Connected { .. }));
    let BusEvent::Firmware { id } = next() else {
        panic!("the firmware event follows")
    };
    assert_eq!(id.to_string(), "visarm 0.1.0");
    worker.send(BusCommand::Move {
        id: 1,
        target: Target {
            joints_deg: [80.0, 0.0, 0.0, 0.0, 0.0],
            gripper_deg: Some(0.0),
        },
    });
    loop {
        if let BusEvent::Sending { .. } = next() {
            break;
        }
    }
    dev.wait_log("the MOVE", |l| l.iter().any(|x| x.starts_with("rx: MOVE")));
    std::thread::sleep(Duration::from_millis(300));
    let pressed = std::time::Instant::now();
    worker.stop();
    let (latency, pose) = loop {
        match next() {
            BusEvent::StopLatency { ms, .. } => {
                let BusEvent::Stopped { pose, .. } = next() else {
                    panic!("Stopped follows the latency")
                };
                break (ms, pose);
            }
            BusEvent::MoveDone { .. } => panic!("the move ran to its end"),
            _ => {}
        }
    };
    eprintln!(
        "soft stop on our firmware (pty, real time): {latency} ms request to STOPPED by the bus's clock, {} ms key to Stopped event by the wall clock",
        pressed.elapsed().as_millis()
    );
    assert!(pose[0] > 2 && pose[0] < 78, "halted mid-move at {pose:?}");
    let rx = dev.received();
    assert_eq!(rx.iter().filter(|l| *l == "STOP").count(), 1, "{rx:?}");
    assert!(
        rx.iter()
            .skip_while(|l| *l != "STOP")
            .all(|l| !l.starts_with("MOVE")),
        "nothing moves after the stop: {rx:?}"
    );
}

/// On an instant device (`--time-scale 0`) a MOVE far longer than the dead-man completes: the
/// device's clock waits for the host's keep-alives instead of running past the dead-man.
#[test]
fn an_instant_device_completes_a_long_timed_move() {
    let dev = Device::spawn(0.0, &["--firmware", "visarm"]);
    let o = dev.arm(&["set", "--joints", "80,-40,40,0,-10", "--json"]);
    dev.assert_success(&o);
    let j = json(&o);
    assert_eq!(j["completed"], true, "{j}");
    let moves = dev
        .received()
        .iter()
        .filter(|l| l.starts_with("MOVE "))
        .count();
    assert_eq!(moves, 1, "{:?}", dev.received());
}
