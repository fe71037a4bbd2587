//! `visarm calibrate-arm`: the arm measures its own joint offsets. It chooses views around the
//! survey pose, moves through them through the servo bus and the safety gate, registers the
//! board at each, fits the model (`crate::calibrate_arm`) and reports every estimate with its
//! sigma; `--write` stores the offsets (and what else was fitted) into the config, unless the
//! fit is poor. Without `--port` it runs on the built-in simulator, as fast as the CPU allows.

use super::calibrate_arm_report::{Measured, answer, write_fit};
use super::values::BiasOverrides;
use super::write_out;
use crate::calibrate_arm::{self as cal, View};
use crate::camera::Frame;
use crate::camera::feed::{CameraFeed, Clock};
use crate::config::{Backend, Config};
use crate::exit::{CommandError, ExitCode};
use crate::joint::{ArmJointsDeg, Joint};
use crate::servo::{BusError, BusSettings, Gate, SerialTransport, ServoBus, Target, Transport};
use crate::sim::backend::{SimOptions, SimRig};
use crate::sim::render::{RenderOptions, Renderer};
use crate::sim::rng::mix64;
use crate::sort::run::RunRig;
use crate::vision::VisionPipeline;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct CalibrateArmArgs {
    /// A real arm on this serial port (opening it resets the Uno), with --camera.
    #[arg(long, value_name = "PATH", requires = "camera")]
    pub port: Option<String>,
    /// The real rig's camera: a V4L2 device (/dev/video4, or an index) or a folder of images.
    #[arg(long, value_name = "DEVICE|DIR", requires = "port")]
    pub camera: Option<String>,
    /// Views the fit uses (default: calibration.views).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(3..=60))]
    pub views: Option<u32>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the fitted values into the config (comments kept, atomically, with a .bak);
    /// refused, with the reason, when the fit is poor.
    #[arg(long)]
    pub write: bool,
    /// Simulator only: the simulated arm's assembly bias, joint=deg (e.g. base=6).
    #[arg(
        long = "sim-bias",
        allow_hyphen_values = true,
        value_name = "JOINT=DEG,.."
    )]
    pub sim_bias: Option<BiasOverrides>,
    /// Simulator only: scene and noise seed (default: sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// The simulator as a rig: the bus, and a camera that renders where the arm truly is.
struct SimCalRig {
    bus: ServoBus<SimRig>,
    renderer: Renderer,
    options: RenderOptions,
    seed: u64,
    frames: u64,
}

impl RunRig for SimCalRig {
    type Link = SimRig;

    fn bus(&mut self) -> &mut ServoBus<SimRig> {
        &mut self.bus
    }

    fn wait_ms(&mut self, ms: u64) {
        let rig = self.bus.transport_mut();
        let now = rig.now_ms();
        rig.idle_until(now + ms);
    }

    fn frame(&mut self) -> Result<Frame, String> {
        self.frames += 1;
        let seed = mix64(self.seed ^ self.frames);
        Ok(self
            .bus
            .transport()
            .snapshot(&self.renderer, &self.options, seed))
    }
}

/// A real arm and its camera.
struct SerialCalRig {
    bus: ServoBus<SerialTransport>,
    camera: CameraFeed,
    clock: Clock,
}

/// How long a look waits for a fresh frame before it fails.
const FRAME_PATIENCE: Duration = Duration::from_secs(5);

impl RunRig for SerialCalRig {
    type Link = SerialTransport;

    fn bus(&mut self) -> &mut ServoBus<SerialTransport> {
        &mut self.bus
    }

    fn wait_ms(&mut self, ms: u64) {
        std::thread::sleep(Duration::from_millis(ms));
    }

    /// The first frame taken after this call.
    fn frame(&mut self) -> Result<Frame, String> {
        self.camera
            .frame_after((self.clock)(), FRAME_PATIENCE)
            .map_err(|e| e.to_string())
    }
}

pub fn run(
    config: &Config,
    path: &Path,
    args: &CalibrateArmArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    let mut config = config.clone();
    if let Some(n) = args.views {
        config.calibration.views = n;
    }
    let (measured, truth) = match &args.port {
        Some(port) => {
            if args.sim_bias.is_some() || args.seed.is_some() {
                return Err(CommandError::bad_input(
                    "--sim-bias and --seed describe the simulator; a real rig (--port) has its own",
                ));
            }
            let camera = args.camera.as_deref().ok_or_else(|| {
                CommandError::bad_input("--port needs --camera DEVICE|DIR: the views need eyes")
            })?;
            (
                measure(&config, &mut serial_rig(&config, port, camera)?)?,
                None,
            )
        }
        None => {
            let (mut rig, truth) = sim_rig(&config, args)?;
            (measure(&config, &mut rig)?, Some(truth))
        }
    };
    let mut outcome = cal_outcome(&config, &measured);
    let written = if args.write && outcome.refusals.is_empty() {
        Some(write_fit(&config, path, &outcome)?)
    } else {
        None
    };
    outcome.backup = written.clone();
    write_out(
        out,
        &answer(&config, &measured, &outcome, truth.as_ref(), args.json)?,
    )?;
    if args.write && written.is_none() {
        return Err(CommandError::new(
            ExitCode::Refused,
            format!(
                "the calibration was not written: {}",
                outcome.refusals.join("; ")
            ),
        ));
    }
    Ok(ExitCode::Ok)
}

/// The simulator with the config's `[sim]` (and `--sim-bias`, `--seed`), and its true
/// offsets for the report.
fn sim_rig(
    config: &Config,
    args: &CalibrateArmArgs,
) -> Result<(SimCalRig, [f64; 5]), CommandError> {
    let sim = match (config.backend, &config.sim) {
        (Backend::Sim, Some(sim)) => sim,
        _ => {
            return Err(CommandError::bad_input(
                "without --port, calibrate-arm runs on the built-in simulator: it needs \
                 backend = \"sim\" and a [sim] section (or give --port PATH --camera DEVICE|DIR)",
            ));
        }
    };
    let mut options = SimOptions::from_sim(sim);
    options.seed = args.seed.unwrap_or(sim.seed);
    options.cube_count = 0;
    let bias = args
        .sim_bias
        .as_ref()
        .map_or(sim.arm.bias_deg, |b| b.apply(sim.arm.bias_deg));
    options.bias = Some(bias);
    let rig = SimRig::new(config, &options).map_err(|e| CommandError::bad_input(e.to_string()))?;
    let bus = ServoBus::open(rig, BusSettings::from_config(config)).map_err(bus_fault)?;
    let renderer =
        Renderer::new(config).map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    Ok((
        SimCalRig {
            bus,
            renderer,
            options: sim.render.clone(),
            seed: options.seed,
            frames: 0,
        },
        bias.as_array(),
    ))
}

fn serial_rig(config: &Config, port: &str, camera: &str) -> Result<SerialCalRig, CommandError> {
    let origin = Instant::now();
    let clock: Clock =
        Arc::new(move || u64::try_from(origin.elapsed().as_millis()).unwrap_or(u64::MAX));
    let period_ms = 1000 / u64::from(config.camera.fps.max(1));
    let source = crate::camera::open_spec(camera, &config.camera, period_ms)
        .map_err(|e| CommandError::bad_input(format!("--camera {camera}: {e}")))?;
    let feed = CameraFeed::spawn(source, Duration::from_millis(period_ms), clock.clone())
        .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    let link = |e: crate::servo::TransportError| {
        CommandError::new(ExitCode::Fault, format!("{port}: {e}"))
    };
    let transport = SerialTransport::from_config(port, &config.serial).map_err(link)?;
    transport.clear_hang_up_on_close().map_err(link)?;
    let bus = ServoBus::open(transport, BusSettings::from_config(config)).map_err(bus_fault)?;
    Ok(SerialCalRig {
        bus,
        camera: feed,
        clock,
    })
}

fn bus_fault(e: BusError) -> CommandError {
    let pose = if e.pose_known() {
        ""
    } else {
        " (the arm's pose is now unknown)"
    };
    CommandError::new(ExitCode::Fault, format!("{e}{pose}"))
}

/// Where the arm stands: the servo angles of q1..q5 read back after the last move, and how
/// each last moved (+1 up, -1 down, 0 not yet).
#[derive(Debug, Clone, Copy, Default)]
struct Stance {
    servo_deg: [f64; 5],
    approach: [f64; 5],
}

/// Moves to `q` through the gate (jaws open) and says where the arm was left.
fn move_to<R: RunRig>(
    rig: &mut R,
    gate: &Gate,
    config: &Config,
    q: &ArmJointsDeg,
    before: Stance,
) -> Result<Stance, CommandError> {
    let target = Target {
        joints_deg: *q,
        gripper_deg: Some(config.gripper.open_deg),
    };
    let plan = gate
        .plan(&target, rig.bus().pose().as_ref())
        .map_err(|r| CommandError::new(ExitCode::Refused, r.to_string()))?;
    let report = rig.bus().move_to(&plan).map_err(bus_fault)?;
    if !report.completed {
        return Err(CommandError::new(
            ExitCode::Fault,
            "a move stopped before its end (a soft stop?): the calibration is abandoned",
        ));
    }
    let map = gate.map();
    let servo_deg = Joint::ARM.map(|j| f64::from(map.channel(j).of(&report.pose)));
    let mut approach = before.approach;
    for ((a, now), was) in approach.iter_mut().zip(servo_deg).zip(before.servo_deg) {
        if now != was {
            *a = (now - was).signum();
        }
    }
    Ok(Stance {
        servo_deg,
        approach,
    })
}

/// Moves to view `q` from the side `side` (+1: every joint first `overshoot` below it in
/// joint angle, -1: above; the wrist roll straight), so that the gear play shows.
fn approach_view<R: RunRig>(
    rig: &mut R,
    gate: &Gate,
    config: &Config,
    q: &ArmJointsDeg,
    side: f64,
    at: Stance,
) -> Result<Stance, CommandError> {
    let overshoot = config.calibration.approach_overshoot_deg;
    let mut at = at;
    if overshoot > 0.0 {
        let mut first = *q;
        for v in first.iter_mut().take(4) {
            *v -= side * overshoot;
        }
        // Past a soft limit: straight in instead.
        let target = Target {
            joints_deg: first,
            gripper_deg: Some(config.gripper.open_deg),
        };
        if gate.check_target(&target).is_ok() {
            at = move_to(rig, gate, config, &first, at)?;
        }
    }
    move_to(rig, gate, config, q, at)
}

/// The views chosen for `config`, visited in order; each registered view's servo angles and
/// board pose.
fn measure<R: RunRig>(config: &Config, rig: &mut R) -> Result<Measured, CommandError> {
    let fault = |e: crate::vision::VisionError| CommandError::new(ExitCode::Fault, e.to_string());
    let gate = Gate::from_config(config);
    let model = cal::nominal(config);
    let start = cal::nominal_params(config);
    let params = cal::params_to_estimate(config);
    let outline = crate::workspace::BoardGeometry::from_config(&config.board)
        .outline(config.vision.board_margin_mm);
    let map = gate.map().clone();
    let servo_arr = |q: &ArmJointsDeg| -> [f64; 5] {
        let mut out = [0.0; 5];
        for ((slot, j), v) in out.iter_mut().zip(Joint::ARM).zip(q) {
            *slot = map.servo_from_joint(j, *v).round();
        }
        out
    };
    let mut pipeline = VisionPipeline::new(config).map_err(fault)?;
    let t0 = rig.bus().transport_mut().now_ms();
    // The survey pose first: the whole-board finder seeds the tracking.
    let survey = config.poses.survey_deg;
    let mut at = Stance::default();
    if let Some(pose) = rig.bus().pose() {
        let map = gate.map();
        at.servo_deg = Joint::ARM.map(|j| f64::from(map.channel(j).of(&pose)));
    }
    at = move_to(rig, &gate, config, &survey, at)?;
    rig.wait_ms(config.calibration.settle_ms);
    let frame = rig
        .frame()
        .map_err(|e| CommandError::new(ExitCode::Fault, format!("camera: {e}")))?;
    // The whole-board finder first; a board partly out of view (a large base offset turns
    // the view) is found by the tracked registration from FK with its base sweep.
    let seed = match crate::vision::survey::register_survey(&mut pipeline, &frame, &survey)
        .map_err(fault)?
    {
        Ok(fix) => fix.pose(),
        Err(miss) => {
            let bgr = crate::vision::pipeline::frame_mat(&frame).map_err(fault)?;
            let mut gray = opencv::core::Mat::default();
            opencv::imgproc::cvt_color_def(&bgr, &mut gray, opencv::imgproc::COLOR_BGR2GRAY)
                .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
            match pipeline.register(&gray, &survey).map_err(fault)?.fix {
                Some(fix) => fix.pose,
                None => {
                    return Err(CommandError::new(
                        ExitCode::NotFound,
                        format!(
                            "the board was not found at the survey pose: {}; clear the board and check the view",
                            miss.reason
                        ),
                    ));
                }
            }
        }
    };
    let mut last = View {
        servo_deg: at.servo_deg,
        approach: at.approach,
        board_in_camera: seed,
    };
    let c = &config.calibration;
    let settings = cal::view_settings(config);
    // The running fit only steers the next view: the prior keeps a few views from sending
    // it off the board; the reported fit (`cal_outcome`) stands on the views alone.
    let fit_settings = cal::FitSettings {
        max_iterations: c.max_iterations as usize,
        min_singular_ratio: c.min_singular_ratio,
        prior: Some(c.steer_prior.clone()),
    };
    // The survey view counts as the first fitted view.
    let mut views_fitted = 1;
    let mut views_held = 0;
    let mut fitted = vec![last.clone()];
    let mut held_out = Vec::new();
    let mut missed = Vec::new();
    let mut taken = vec![survey];
    let mut current = start.clone();
    // Each view is chosen with the fit so far, so that the board stays in view however far
    // the arm is off its model.
    for k in 0..2 * (c.views + c.held_out_views) {
        if views_fitted + views_held >= c.views + c.held_out_views {
            break;
        }
        // A view with the whole board and its paper in view registers best; when the fit so
        // far leaves none (a bent bracket or a long camera), one that shows the corners the
        // fit compares will do.
        let Some(joints_deg) = cal::next_view(
            &model, &current, &params, &survey, &taken, &outline, &settings, &servo_arr,
        )
        .or_else(|| {
            cal::next_view(
                &model,
                &current,
                &params,
                &survey,
                &taken,
                &model.board_points,
                &settings,
                &servo_arr,
            )
        }) else {
            break;
        };
        taken.push(joints_deg);
        let held = views_fitted >= c.views;
        let side = if k % 2 == 0 { 1.0 } else { -1.0 };
        at = approach_view(rig, &gate, config, &joints_deg, side, at)?;
        rig.wait_ms(c.settle_ms);
        // The prior: the last measured pose moved as the model says the camera moved.
        let moved = model.board_in_camera(&current, &at.servo_deg, &at.approach)
            * model
                .board_in_camera(&current, &last.servo_deg, &last.approach)
                .inverse()
            * last.board_in_camera;
        let mut got = Vec::new();
        let mut miss = None;
        for f in 0..c.frames_per_view.max(1) {
            if f > 0 {
                rig.wait_ms(c.frame_gap_ms);
            }
            let frame = rig
                .frame()
                .map_err(|e| CommandError::new(ExitCode::Fault, format!("camera: {e}")))?;
            pipeline.set_last_good(Some(
                got.first().map_or(moved, |v: &View| v.board_in_camera),
            ));
            let bgr = crate::vision::pipeline::frame_mat(&frame).map_err(fault)?;
            let mut gray = opencv::core::Mat::default();
            opencv::imgproc::cvt_color_def(&bgr, &mut gray, opencv::imgproc::COLOR_BGR2GRAY)
                .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
            let registered = pipeline.register(&gray, &joints_deg).map_err(fault)?;
            match registered.fix {
                Some(fix) if fix.corners_used >= c.min_view_corners as usize => got.push(View {
                    servo_deg: at.servo_deg,
                    approach: at.approach,
                    board_in_camera: fix.pose,
                }),
                Some(fix) => {
                    miss = Some(format!(
                        "only {} board corners registered (calibration.min_view_corners = {})",
                        fix.corners_used, c.min_view_corners
                    ))
                }
                None => miss = Some(registered.note.unwrap_or_default()),
            }
        }
        match (got.first().cloned(), miss) {
            (Some(first), None) => {
                last = first;
                if held {
                    views_held += 1;
                    held_out.extend(got);
                } else {
                    views_fitted += 1;
                    fitted.extend(got);
                    current = cal::fit(&model, &start, &params, &fitted, &fit_settings).params;
                }
            }
            (_, why) => missed.push((joints_deg, why.unwrap_or_default())),
        }
    }
    move_to(rig, &gate, config, &survey, at)?;
    let t1 = rig.bus().transport_mut().now_ms();
    Ok(Measured {
        views_fitted,
        views_held,
        fitted,
        held_out,
        missed,
        arm_time_s: t1.saturating_sub(t0) as f64 / 1000.0,
    })
}

/// The fit of the measured views and its judgement, with the named poses checked against
/// the new offsets.
fn cal_outcome(config: &Config, m: &Measured) -> super::calibrate_arm_report::Outcome {
    let model = cal::nominal(config);
    let start = cal::nominal_params(config);
    let params = cal::params_to_estimate(config);
    let c = &config.calibration;
    let settings = cal::FitSettings {
        max_iterations: c.max_iterations as usize,
        min_singular_ratio: c.min_singular_ratio,
        prior: None,
    };
    let fit = cal::fit(&model, &start, &params, &m.fitted, &settings);
    let limits = cal::Limits {
        required: vec![
            Joint::Base,
            Joint::Shoulder,
            Joint::Elbow,
            Joint::WristPitch,
        ],
        max_offset_deg: c.max_offset_deg,
        gain_range: c.gain_range,
        max_sigma_deg: c.max_sigma_deg,
        max_residual_px: c.max_residual_px,
    };
    let mut judged = cal::judge(&model, &start, &fit, &m.fitted, &m.held_out, &limits);
    if m.views_fitted < 3 {
        judged.refusals.push(format!(
            "only {} views registered: too few to fit",
            m.views_fitted
        ));
    }
    let new = super::calibrate_arm_report::with_fit(config, &fit);
    let gate = Gate::from_config(&new);
    for (name, q) in [
        ("home", config.poses.home_deg),
        ("survey", config.poses.survey_deg),
    ] {
        let target = Target {
            joints_deg: q,
            gripper_deg: Some(config.gripper.open_deg),
        };
        if let Err(r) = gate.check_target(&target) {
            judged
                .refusals
                .push(format!("the {name} pose would be unreachable: {r}"));
        }
    }
    super::calibrate_arm_report::Outcome {
        refusals: judged.refusals.clone(),
        fit,
        judged,
        backup: None,
    }
}
