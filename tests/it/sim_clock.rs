//! The simulator's one clock: live it runs by itself (the world and the camera's timestamps move
//! on while nobody talks to the firmware); headless it stands still until someone waits, then
//! jumps.

use std::path::Path;
use std::time::{Duration, Instant};
use visarm::config::Config;
use visarm::servo::Transport;
use visarm::sim::backend::{SimOptions, SimRig};

fn rig(time_scale: Option<f64>) -> SimRig {
    let config = Config::load(Path::new("config/visarm.toml")).unwrap();
    let mut options = SimOptions::from_sim(config.sim.as_ref().unwrap());
    options.time_scale = time_scale;
    SimRig::new(&config, &options).unwrap()
}

/// Waits (up to a generous deadline, never as a speed claim) until `done` holds.
fn eventually(mut done: impl FnMut() -> bool) -> bool {
    let give_up = Instant::now() + Duration::from_secs(30);
    while Instant::now() < give_up {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    false
}

#[test]
fn a_live_rig_moves_on_while_nobody_reads() {
    // 100 simulated seconds per wall second.
    let rig = rig(Some(0.01));
    assert!(rig.is_live());
    let truth = rig.truth();
    let t0 = truth.scene().time_ms;
    assert!(
        eventually(|| truth.scene().time_ms >= t0 + 2_000),
        "the world's time stayed at {} ms",
        truth.scene().time_ms
    );
}

#[test]
fn a_live_rig_finishes_a_set_nobody_waits_for() {
    let mut rig = rig(Some(0.05));
    let truth = rig.truth();
    // The board boots (bootloader, then the sketch) by itself; then a SET is written and never
    // read back: the firmware and the physics still carry it out.
    let clock = rig.clock();
    assert!(eventually(|| clock.now_ms() > 3_000));
    rig.write(b"SET 25 0 0 0 0 0\n").unwrap();
    assert!(
        eventually(|| truth.scene().arm.joints_deg[0] > 20.0),
        "the base stayed at {:.1} deg",
        truth.scene().arm.joints_deg[0]
    );
    // What the firmware printed meanwhile waits for the next read, in order.
    let mut text = Vec::new();
    while !String::from_utf8_lossy(&text).contains("COUNT=6\r\nREADY") {
        let deadline = rig.now_ms() + 5_000;
        let bytes = rig.read(deadline).unwrap();
        assert!(!bytes.is_empty(), "{}", String::from_utf8_lossy(&text));
        text.extend(bytes);
    }
}

#[test]
fn a_headless_rig_stands_still_until_someone_waits_then_jumps() {
    let mut rig = rig(None);
    assert!(!rig.is_live());
    let truth = rig.truth();
    let t0 = truth.scene().time_ms;
    std::thread::sleep(Duration::from_millis(30));
    assert_eq!(
        truth.scene().time_ms,
        t0,
        "no wall time leaks into a headless run"
    );
    rig.idle_until(120_000);
    assert_eq!(
        truth.scene().time_ms,
        120_000,
        "waiting moved the world's time"
    );
}

#[test]
fn the_time_scale_can_change_while_the_rig_runs() {
    let rig = rig(Some(1.0));
    let clock = rig.clock();
    clock.set_time_scale(Some(0.001));
    let t = clock.now_ms();
    assert!(eventually(|| clock.now_ms() >= t + 10_000));
    assert_eq!(clock.time_scale(), Some(0.001));
}
