//! `visarm calibrate-arm`: the arm measures its own joint offsets. It chooses views around the
//! survey pose, moves through them through the servo bus and the safety gate, registers the
//! board at each, fits the model (`crate::calibrate_arm`) and reports every estimate with its
//! sigma; `--write` stores the offsets (and what else was fitted) into the config, unless the
//! fit is poor. Without `--port` it runs on the built-in simulator, as fast as the CPU allows.

use super::calibrate_arm_report::{answer, write_fit};
use super::values::BiasOverrides;
use super::write_out;
use crate::calibrate_arm::{self as cal, Action, Measured, Reply};
use crate::camera::Frame;
use crate::camera::feed::{CameraFeed, Clock};
use crate::config::{Backend, Config};
use crate::exit::{CommandError, ExitCode};
use crate::servo::{BusError, BusSettings, Gate, SerialTransport, ServoBus, Transport};
use crate::sim::backend::{SimOptions, SimRig};
use crate::sim::render::{RenderOptions, Renderer};
use crate::sim::rng::mix64;
use crate::sort::run::RunRig;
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

    fn frame(&mut self) -> Result<Frame, crate::sort::FrameError> {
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
    fn frame(&mut self) -> Result<Frame, crate::sort::FrameError> {
        self.camera
            .frame_after((self.clock)(), FRAME_PATIENCE)
            .map_err(crate::sort::FrameError::from)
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
    let mut outcome = cal::outcome(&config, &measured);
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

/// Carries the session's steps out on `rig`: its moves through the gate (jaws open), its
/// waits on the rig's clock, its looks on the rig's frames; the views measured.
fn measure<R: RunRig>(config: &Config, rig: &mut R) -> Result<Measured, CommandError> {
    let fault = |e: crate::vision::VisionError| CommandError::new(ExitCode::Fault, e.to_string());
    let gate = Gate::from_config(config);
    let mut looker = cal::Looker::new(config).map_err(fault)?;
    let t0 = rig.bus().transport_mut().now_ms();
    let mut session = cal::Session::new(config, rig.bus().pose().as_ref());
    while let Some(action) = session.next() {
        let reply = match action {
            Action::Move(target) => {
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
                Reply::Moved(report.pose)
            }
            Action::Wait(ms) => {
                rig.wait_ms(ms);
                Reply::Waited
            }
            Action::Look(look) => {
                let frame = rig
                    .frame()
                    .map_err(|e| CommandError::new(ExitCode::Fault, format!("camera: {e}")))?;
                looker.look(&look, &frame).map_err(fault)?
            }
        };
        session.feed(reply);
    }
    if let Some(failure) = session.failure() {
        return Err(CommandError::new(ExitCode::NotFound, failure.to_string()));
    }
    let t1 = rig.bus().transport_mut().now_ms();
    Ok(session.measured(t1.saturating_sub(t0) as f64 / 1000.0))
}
