//! `visarm sort --sim --headless`: a whole sort run on the built-in simulator, without a
//! terminal, as fast as the CPU allows (the simulated clock jumps), then a report held against
//! the simulator's truth. Exit 5 when a fault stopped the run.

use super::sort_drive::drive;
use super::values::{BiasOverrides, cube_count, light_level};
use super::write_out;
use crate::camera::Frame;
use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use crate::record::{Recorder, RecordingTransport};
use crate::report::{Audit, RunReport, RunTimes};
use crate::servo::{BusSettings, Gate, ServoBus};
use crate::sim::backend::{SimOptions, SimRig};
use crate::sim::firmware::{Fault, Faults};
use crate::sim::render::{RenderOptions, Renderer};
use crate::sim::rng::mix64;
use crate::sort::run::RunRig;
use crate::sort::{Engine, EngineState, MotionStyle};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct SortArgs {
    /// Run on the built-in simulator.
    #[arg(long, conflicts_with = "port")]
    pub sim: bool,
    /// Run on a real arm on this serial port (opening it resets the Uno), with --camera.
    #[arg(long, value_name = "PATH", requires = "camera")]
    pub port: Option<String>,
    /// The real rig's camera: a V4L2 device (/dev/video4, or an index) or a folder of images.
    #[arg(long, value_name = "DEVICE|DIR", requires = "port")]
    pub camera: Option<String>,
    /// With --port: the device's clock, wall s per device s (only for a `visarm sim device
    /// --pty --time-scale F`; a real Uno runs at 1).
    #[arg(long, default_value_t = crate::time_scale::TimeScale::REAL_TIME, value_name = "F", requires = "port")]
    pub time_scale: crate::time_scale::TimeScale,
    /// No terminal: run the whole job and print a report.
    #[arg(long)]
    pub headless: bool,
    /// Scene and noise seed (default: sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Cubes on the board (default: sim.cube_count).
    #[arg(long, value_parser = cube_count)]
    pub cubes: Option<u32>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Light level, 1.0 nominal (default: sim.render.light_level).
    #[arg(long, value_name = "F", value_parser = light_level)]
    pub light: Option<f64>,
    /// The simulated arm's assembly bias, joint=deg (e.g. base=6).
    #[arg(
        long = "sim-bias",
        allow_hyphen_values = true,
        value_name = "JOINT=DEG,.."
    )]
    pub sim_bias: Option<BiasOverrides>,
    /// Faults of the simulated firmware, comma-separated.
    #[arg(
        long = "sim-faults",
        value_enum,
        value_delimiter = ',',
        value_name = "LIST"
    )]
    pub sim_faults: Vec<Fault>,
    /// How the arm moves: `planned` (straight to each waypoint; after each pick a grasp check
    /// at the lift pose, and a cube not held is tried again, up to --max-retries grasps)
    /// or `original` (the paper's sequence: the vertical home pose before every move, one joint
    /// at a time, fixed pauses, every cube of one frame with no grasp check; then it looks
    /// again and repeats the round for the cubes still on the board, up to --max-retries
    /// rounds).
    #[arg(long, value_enum, default_value_t = MotionStyle::Planned, hide_possible_values = true, value_name = "planned|original")]
    pub motion: MotionStyle,
    /// Grasps tried per cube; with --motion original, rounds (default: sort.max_attempts).
    #[arg(long = "max-retries", value_name = "N", value_parser = clap::value_parser!(u32).range(1..=20))]
    pub max_retries: Option<u32>,
    /// Record the session (frames, transcript, events, detections, config) into DIR.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
}

/// The simulator as the runner sees it: the bus, the rig's clock, a camera that renders the
/// scene as the arm truly is.
struct SimRunRig {
    bus: ServoBus<RecordingTransport<SimRig>>,
    renderer: Renderer,
    options: RenderOptions,
    seed: u64,
    frames: u64,
}

impl RunRig for SimRunRig {
    type Link = RecordingTransport<SimRig>;

    fn bus(&mut self) -> &mut ServoBus<Self::Link> {
        &mut self.bus
    }

    fn wait_ms(&mut self, ms: u64) {
        let rig = self.bus.transport_mut().inner_mut();
        let now = crate::servo::Transport::now_ms(rig);
        rig.idle_until(now + ms);
    }

    fn frame(&mut self) -> Result<Frame, crate::sort::FrameError> {
        self.frames += 1;
        let seed = mix64(self.seed ^ self.frames);
        Ok(self
            .bus
            .transport()
            .inner()
            .snapshot(&self.renderer, &self.options, seed))
    }
}

/// Refuses a run without `--headless` and quiets OpenCV's own log: the first thing either run
/// (this one, [`super::sort_rig::run`]) does.
pub(super) fn headless_only(args: &SortArgs) -> Result<(), CommandError> {
    if !args.headless {
        return Err(CommandError::bad_input(
            "give --headless; to step through a sort run interactively open the console (`visarm`) and press n",
        ));
    }
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    Ok(())
}

/// The run on the simulator (`--port` goes to [`super::sort_rig::run`] instead).
pub fn run(
    config: &Config,
    args: &SortArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    headless_only(args)?;
    if !args.sim {
        return Err(CommandError::bad_input(
            "say where to sort: --sim (the built-in simulator) or --port PATH --camera DEVICE|DIR",
        ));
    }
    let sim = config
        .sim
        .as_ref()
        .ok_or_else(|| CommandError::bad_input("--sim needs a [sim] section in the config"))?;
    let mut options = SimOptions::from_sim(sim);
    options.seed = args.seed.unwrap_or(sim.seed);
    options.cube_count = args.cubes.unwrap_or(sim.cube_count) as usize;
    options.bias = args.sim_bias.as_ref().map(|b| b.apply(sim.arm.bias_deg));
    options.faults = args
        .sim_faults
        .iter()
        .fold(Faults::none(), |f, fault| f.with(*fault));
    let mut render = sim.render.clone();
    if let Some(light) = args.light {
        render.light_level = light;
    }
    let wall = Instant::now();
    let rig = SimRig::new(config, &options).map_err(|e| CommandError::bad_input(e.to_string()))?;
    let truth = rig.truth();
    let mut audit = Audit::new(&truth);
    let mut engine = Engine::new(config, args.motion, args.max_retries);
    let bus = match ServoBus::open(
        RecordingTransport::new(rig),
        BusSettings::from_config(config),
    ) {
        Ok(bus) => bus,
        Err(e) => {
            // The simulated firmware did not answer (--sim-faults silent, garble): the run
            // never started, and the report says so.
            let fault = format!("connect: {e}");
            let times = RunTimes {
                sim_s: 0.0,
                firmware_limit_s: 0.0,
                wall_s: wall.elapsed().as_secs_f64(),
            };
            let report = audit.report(&engine, &truth, times, Some(fault.clone()));
            write_out(out, &report_text(&report, args.json)?)?;
            return Err(CommandError::new(ExitCode::Fault, fault).with_source(e));
        }
    };
    let start_ms = bus.transport().inner().modelled_ms();
    let mut rig = SimRunRig {
        bus,
        renderer: Renderer::new(config)
            .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?,
        options: render,
        seed: options.seed,
        frames: 0,
    };
    let mut recorder = match &args.record {
        Some(dir) => Some(
            Recorder::create(dir, &config_text(config)?)
                .map_err(|e| CommandError::bad_input(e.to_string()).with_source(e))?,
        ),
        None => None,
    };
    let mut perception = crate::sort::eyes::VisionEyes::new(config)
        .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    let gate = Gate::from_config(config);
    let cube_mm = config.vision.cube_size_mm;
    let driven = drive(
        &mut engine,
        &mut rig,
        &gate,
        &mut perception,
        recorder.as_mut(),
        &mut |action, outcome| audit.on_step(action, outcome, &truth, cube_mm),
    );
    let sim_ms = rig.bus.transport().inner().modelled_ms() - start_ms;
    let times = RunTimes {
        sim_s: sim_ms as f64 / 1000.0,
        firmware_limit_s: driven.firmware_limit_ms as f64 / 1000.0,
        wall_s: wall.elapsed().as_secs_f64(),
    };
    let mut report = audit.report(&engine, &truth, times, None);
    report.recording_error = driven.record_error.as_ref().map(ToString::to_string);
    write_out(out, &report_text(&report, args.json)?)?;
    if let Some(e) = driven.record_error {
        return Err(recording_stopped(e));
    }
    Ok(match engine.state() {
        EngineState::Faulted(_) => ExitCode::Fault,
        _ => ExitCode::Ok,
    })
}

/// The error when the recording stopped during a run (exit 5), naming the file.
pub(super) fn recording_stopped(e: crate::record::RecordError) -> CommandError {
    CommandError::new(
        ExitCode::Fault,
        format!("the recording stopped: {e}; the run went on without it"),
    )
    .with_source(e)
}

/// The config as TOML, for the recording.
pub(super) fn config_text(config: &Config) -> Result<String, CommandError> {
    toml::to_string(config).map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))
}

fn report_text(r: &RunReport, json: bool) -> Result<String, CommandError> {
    if json {
        return serde_json::to_string(r)
            .map(|j| format!("{j}\n"))
            .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()));
    }
    let per = |s: Option<f64>| s.map_or_else(|| "-".to_string(), |s| format!("{s:.1} s"));
    let mut s = format!(
        "sorted {} of {} ({} misplaced, {} left)\n\
         grasps: {} attempts, {} first-try successes; grasp check: {} false positives, {} false negatives\n\
         localization error: mean {:.2} mm, max {:.2} mm\n\
         time: {:.1} s simulated ({:.1} s the firmware's own limit for its moves), {:.1} s wall\n\
         per pick cycle {}, per cube sorted {}\n",
        r.cubes_sorted_correctly,
        r.cubes_total,
        r.cubes_misplaced,
        r.cubes_left,
        r.grasp_attempts,
        r.first_try_successes,
        r.verify_false_positives,
        r.verify_false_negatives,
        r.localization_error_mm.mean,
        r.localization_error_mm.max,
        r.sim_time_s,
        r.firmware_limit_s,
        r.wall_time_s,
        per(r.time_per_pick_cycle_s),
        per(r.time_per_cube_sorted_s),
    );
    if let Some(v) = &r.visual_servo {
        s.push_str(&servo_lines(v));
    }
    let cubes = r
        .cubes
        .iter()
        .map(|c| (c.color.as_str(), c.result, c.attempts, c.reason.as_deref()));
    s.push_str(&cube_lines(cubes, &r.faults));
    if let Some(e) = &r.recording_error {
        s.push_str(&format!("recording stopped: {e}\n"));
    }
    Ok(s)
}

/// The report's per-cube lines (colour, result, attempts, and why when given up) and faults,
/// shared by the simulator's and a real rig's reports.
pub(super) fn cube_lines<'a>(
    cubes: impl Iterator<Item = (&'a str, &'a str, u32, Option<&'a str>)>,
    faults: &[String],
) -> String {
    let mut s = String::new();
    for (color, result, attempts, reason) in cubes {
        s.push_str(&format!("  {color:<8} {result:<10} {attempts} attempt(s)"));
        if let Some(why) = reason {
            s.push_str(&format!(": {why}"));
        }
        s.push('\n');
    }
    for f in faults {
        s.push_str(&format!("fault: {f}\n"));
    }
    s
}

/// The visual servo's part of the report: its totals, then every look with its numbers.
fn servo_lines(v: &crate::report::ServoSummary) -> String {
    let mut s = format!(
        "visual servo: {} look(s) for {} grasp(s) ({:.2} per grasp, {} unmeasured); the last \
         look of a grasp found the cube off by {:.1} mm mean, {:.1} mm max\n",
        v.looks,
        v.grasps,
        v.mean_looks_per_grasp,
        v.unmeasured_looks,
        v.last_offset_mm.mean,
        v.last_offset_mm.max
    );
    for l in &v.log {
        match l.shift_mm {
            Some([x, y, z]) => s.push_str(&format!(
                "  {} look {}: off by ({x:+.1}, {y:+.1}, {z:+.1}) mm: {}\n",
                l.cube, l.look, l.detail
            )),
            None => s.push_str(&format!("  {} look {}: {}\n", l.cube, l.look, l.detail)),
        }
    }
    s
}
