//! The sort engine's planning against the simulator's physics, with a perfect-eyes perception
//! double (the test reads the truth so that only the engine and its geometry are under test;
//! the engine itself never sees it): every cube reaches its bin, mostly on the first try, with
//! the jaws squared to each cube's yaw and the pads on its centre.

use crate::perfect_eyes::PerfectEyes;
use crate::support::config;
use visarm::camera::Frame;
use visarm::config::Config;
use visarm::servo::{BusSettings, Gate, ServoBus};
use visarm::sim::backend::{SimOptions, SimRig, Truth};
use visarm::sort::run::{RunRig, run_to_end};
use visarm::sort::{Action, Engine, EngineState, MotionStyle, Outcome};

struct Rig {
    bus: ServoBus<SimRig>,
}

impl RunRig for Rig {
    type Link = SimRig;
    fn bus(&mut self) -> &mut ServoBus<SimRig> {
        &mut self.bus
    }
    fn wait_ms(&mut self, ms: u64) {
        let t = self.bus.transport_mut();
        let now = visarm::servo::Transport::now_ms(t);
        t.idle_until(now + ms);
    }
    fn frame(&mut self) -> Result<Frame, visarm::sort::FrameError> {
        Ok(Frame {
            width_px: 1,
            height_px: 1,
            bgr: vec![0; 3],
            seq: 0,
            timestamp_ms: 0,
        })
    }
}

struct RunResult {
    engine: Engine,
    truth: Truth,
    cubes: usize,
    sim_ms: u64,
}

fn run(config: &Config, seed: u64, cubes: usize, style: MotionStyle) -> RunResult {
    let mut options = SimOptions::from_sim(config.sim.as_ref().unwrap());
    options.seed = seed;
    options.cube_count = cubes;
    let sim = SimRig::new(config, &options).unwrap();
    let truth = sim.truth();
    let bus = ServoBus::open(sim, BusSettings::from_config(config)).unwrap();
    let start = bus.transport().modelled_ms();
    let mut rig = Rig { bus };
    let gate = Gate::from_config(config);
    let mut eyes = PerfectEyes {
        truth: truth.clone(),
        size_mm: config.vision.cube_size_mm,
    };
    let mut engine = Engine::new(config, style, None);
    run_to_end(
        &mut engine,
        &mut rig,
        &gate,
        &mut eyes,
        2_000,
        &mut |_: &Action, _: &Outcome| {},
    );
    let sim_ms = rig.bus.transport().modelled_ms() - start;
    RunResult {
        engine,
        truth,
        cubes,
        sim_ms,
    }
}

#[test]
fn every_cube_reaches_its_bin_mostly_on_the_first_try() {
    let config = config();
    let mut first_try = 0;
    let mut total = 0;
    for seed in 1..=4 {
        let r = run(&config, seed, 6, MotionStyle::Planned);
        assert_eq!(
            *r.engine.state(),
            EngineState::Finished,
            "seed {seed}: {:?}",
            r.engine.faults
        );
        let score = r.truth.scene().world.score();
        assert_eq!(
            (score.correct, score.wrong),
            (r.cubes, 0),
            "seed {seed}: every cube in its own bin; engine cubes {:#?}",
            r.engine.cubes().all()
        );
        first_try += r.engine.first_try_successes;
        total += r.cubes as u32;
    }
    assert!(
        f64::from(first_try) >= 0.9 * f64::from(total),
        "{first_try} of {total} on the first try"
    );
}

#[test]
fn the_original_motion_is_much_slower_per_cube() {
    let config = config();
    let planned = run(&config, 3, 3, MotionStyle::Planned);
    let original = run(&config, 3, 3, MotionStyle::Original);
    assert_eq!(*planned.engine.state(), EngineState::Finished);
    assert_eq!(*original.engine.state(), EngineState::Finished);
    assert!(
        original.sim_ms > 2 * planned.sim_ms,
        "original {} ms vs planned {} ms",
        original.sim_ms,
        planned.sim_ms
    );
}

/// The shipped config (its driver asks `HELLO`) with our firmware in the simulator.
fn ours() -> Config {
    let mut c = config();
    if let Some(sim) = c.sim.as_mut() {
        sim.firmware = visarm::config::SimFirmware::Visarm;
    }
    c
}

#[test]
fn on_our_firmware_every_cube_is_sorted_in_whole_timed_moves_within_the_limits() {
    let config = ours();
    let mut first_try = 0;
    let mut total = 0;
    let mut ours_ms = 0;
    let mut original_ms = 0;
    for seed in 1..=2 {
        let r = run(&config, seed, 6, MotionStyle::Planned);
        assert_eq!(
            *r.engine.state(),
            EngineState::Finished,
            "seed {seed}: {:?}",
            r.engine.faults
        );
        let score = r.truth.scene().world.score();
        assert_eq!((score.correct, score.wrong), (r.cubes, 0), "seed {seed}");
        first_try += r.engine.first_try_successes;
        total += r.cubes as u32;
        ours_ms += r.sim_ms;
        original_ms += run(&crate::support::config(), seed, 6, MotionStyle::Planned).sim_ms;
    }
    let per_cube_s = ours_ms as f64 / 1000.0 / f64::from(total);
    eprintln!(
        "ours {per_cube_s:.2} s/cube, the original {:.2} s/cube (perfect eyes, seeds 1-2)",
        original_ms as f64 / 1000.0 / f64::from(total)
    );
    assert!(
        f64::from(first_try) >= 0.9 * f64::from(total),
        "{first_try} of {total}"
    );
    assert!(per_cube_s <= 8.0, "{per_cube_s} s of arm time per cube");
    assert!(
        original_ms > 3 * ours_ms,
        "original {original_ms} ms vs ours {ours_ms} ms"
    );
}

#[test]
fn on_our_firmware_the_device_receives_only_timed_moves_within_the_limits() {
    use visarm::servo::timed::fastest_s;
    let config = ours();
    let mut options = SimOptions::from_sim(config.sim.as_ref().unwrap());
    options.seed = 3;
    options.cube_count = 2;
    let sim = SimRig::new(&config, &options).unwrap();
    let wire = sim.wiretap();
    let truth = sim.truth();
    let bus = ServoBus::open(sim, BusSettings::from_config(&config)).unwrap();
    let mut rig = Rig { bus };
    let mut eyes = PerfectEyes {
        truth,
        size_mm: config.vision.cube_size_mm,
    };
    let mut engine = Engine::new(&config, MotionStyle::Planned, None);
    let gate = Gate::from_config(&config);
    run_to_end(
        &mut engine,
        &mut rig,
        &gate,
        &mut eyes,
        2_000,
        &mut |_: &Action, _: &Outcome| {},
    );
    assert_eq!(*engine.state(), EngineState::Finished);
    let lines = wire.written_lines();
    let mut at = [0.0f64; 6];
    let mut moves = 0;
    for l in &lines {
        if l == "GET" || l == "HELLO" {
            continue;
        }
        let w: Vec<f64> = l
            .strip_prefix("MOVE ")
            .unwrap_or_else(|| panic!("only MOVE, GET and HELLO reach our firmware: {l}"))
            .split(' ')
            .map(|x| x.parse().unwrap())
            .collect();
        let (ms, to) = (w[0], &w[1..]);
        for ch in 0..6 {
            assert!(to[ch].is_finite() && to[ch].abs() <= 90.0, "{l}");
            let need = fastest_s(
                (to[ch] - at[ch]).abs(),
                f64::from(config.firmware.speed_deg_per_s[ch]),
                f64::from(config.firmware.accel_deg_per_s2[ch]),
            );
            assert!(ms >= need * 1000.0 - 1e-6, "channel {ch} too fast in {l}");
            at[ch] = to[ch];
        }
        moves += 1;
    }
    assert!(moves >= 10, "{moves} moves");
}
