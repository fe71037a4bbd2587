//! Command round-trip overhead of the servo bus: the simulated device over a real pty at
//! time-scale 0 (no modelled motion, so what is measured is everything else: serial I/O,
//! framing, the protocol, the read-back), against the in-process SimLink on its simulated
//! clock (the driver's own CPU cost) in the same run. Prints the ratios at the end.

// Benchmarks are test code: a failed setup aborts the run like a failed test, and clippy.toml
// allows unwrap and expect only in #[test] and #[cfg(test)] code, which criterion benches are not.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use visarm::config::Config;
use visarm::servo::{BusSettings, Gate, SerialTransport, ServoBus, Target, Transport};
use visarm::sim::firmware::{Faults, Scenario, SimLink};

const CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/visarm.toml");

struct Device(Child, String);

impl Drop for Device {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn_device() -> Device {
    let mut child = Command::new(env!("CARGO_BIN_EXE_visarm"))
        .args([
            "--config",
            CONFIG,
            "sim",
            "device",
            "--pty",
            "--time-scale",
            "0",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn the simulated device");
    let mut path = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut path)
        .unwrap();
    Device(child, path.trim().to_string())
}

fn config() -> Config {
    Config::load(Path::new(CONFIG)).unwrap()
}

/// A move of one degree on the base, back and forth: one SET and its GET read-back.
fn toggle<T: Transport>(bus: &mut ServoBus<T>, gate: &Gate, flip: &mut bool) {
    *flip = !*flip;
    let q = [if *flip { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0, 0.0];
    let plan = gate
        .plan(
            &Target {
                joints_deg: q,
                gripper_deg: Some(0.0),
            },
            bus.pose().as_ref(),
        )
        .unwrap();
    assert!(bus.move_to(&plan).unwrap().completed);
}

fn mean_of<F: FnMut()>(n: u32, mut f: F) -> Duration {
    let start = Instant::now();
    for _ in 0..n {
        f();
    }
    start.elapsed() / n
}

fn roundtrip(c: &mut Criterion) {
    let config = config();
    let gate = Gate::from_config(&config);
    let device = spawn_device();
    let serial = SerialTransport::from_config(&device.1, &config.serial).unwrap();
    let mut pty = ServoBus::open(
        serial,
        BusSettings::from_config(&config).with_time_scale(0.0),
    )
    .unwrap();
    let link = SimLink::from_config(&config.serial, Faults::none(), Scenario::default());
    let mut sim = ServoBus::open(link, BusSettings::from_config(&config)).unwrap();

    let mut group = c.benchmark_group("servo_roundtrip");
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(3));
    group.bench_function("pty/get", |b| b.iter(|| pty.get().unwrap()));
    group.bench_function("simlink/get", |b| b.iter(|| sim.get().unwrap()));
    let mut flip = false;
    group.bench_function("pty/set_with_readback", |b| {
        b.iter(|| toggle(&mut pty, &gate, &mut flip))
    });
    let mut flip = false;
    group.bench_function("simlink/set_with_readback", |b| {
        b.iter(|| toggle(&mut sim, &gate, &mut flip))
    });
    group.finish();

    // The same, timed plainly, for the ratios.
    let n = 300;
    let pty_get = mean_of(n, || {
        pty.get().unwrap();
    });
    let sim_get = mean_of(n, || {
        sim.get().unwrap();
    });
    let mut flip = false;
    let pty_set = mean_of(n, || toggle(&mut pty, &gate, &mut flip));
    let mut flip = false;
    let sim_set = mean_of(n, || toggle(&mut sim, &gate, &mut flip));
    let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64().max(1e-12);
    println!("round-trip overhead beyond modelled motion (mean of {n}):");
    println!(
        "  GET:              pty {pty_get:?}  simlink {sim_get:?}  ratio {:.0}x",
        ratio(pty_get, sim_get)
    );
    println!(
        "  SET + read-back:  pty {pty_set:?}  simlink {sim_set:?}  ratio {:.0}x",
        ratio(pty_set, sim_set)
    );
}

criterion_group!(benches, roundtrip);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
}
