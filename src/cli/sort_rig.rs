//! `visarm sort --headless --port PATH --camera DEVICE|DIR`: the same engine and runner on a
//! real arm. The port is opened once per run (that resets the Uno; the bus waits for its
//! banner), looks take the first camera frame from after the arm settled, and the report says
//! what the engine saw and did: there is no truth to compare with on a real rig.

use super::sort::{SortArgs, config_text, cube_lines, headless_only, recording_stopped};
use super::sort_drive::drive;
use super::write_out;
use crate::camera::Frame;
use crate::camera::feed::{CameraFeed, Clock};
use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use crate::record::{Recorder, RecordingTransport};
use crate::servo::{BusError, BusSettings, Gate, SerialTransport, ServoBus};
use crate::sort::run::RunRig;
use crate::sort::{CubeStatus, Engine, EngineState};
use serde::Serialize;
use std::io::Write;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a look waits for a fresh frame before it fails.
const FRAME_PATIENCE: Duration = Duration::from_secs(5);

struct SerialRunRig {
    bus: ServoBus<RecordingTransport<SerialTransport>>,
    camera: CameraFeed,
    clock: Clock,
    /// Wall seconds per device second (1 for a real Uno).
    time_scale: f64,
}

impl RunRig for SerialRunRig {
    type Link = RecordingTransport<SerialTransport>;

    fn bus(&mut self) -> &mut ServoBus<Self::Link> {
        &mut self.bus
    }

    fn wait_ms(&mut self, ms: u64) {
        std::thread::sleep(Duration::from_secs_f64(
            ms as f64 / 1000.0 * self.time_scale,
        ));
    }

    /// The first frame taken after this call (an older one may show the arm still moving).
    fn frame(&mut self) -> Result<Frame, crate::sort::FrameError> {
        self.camera
            .frame_after((self.clock)(), FRAME_PATIENCE)
            .map_err(crate::sort::FrameError::from)
    }
}

/// One cube as the engine knows it.
#[derive(Debug, Serialize)]
struct RigCube {
    color: String,
    attempts: u32,
    /// placed | skipped | failed | left
    result: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<String>,
}

#[derive(Debug, Serialize)]
struct RigReport {
    port: String,
    camera: String,
    cubes_seen: usize,
    cubes_placed: usize,
    cubes_left: usize,
    grasp_attempts: u32,
    first_try_successes: u32,
    /// The firmware's own time for the moves made, each as one `SET`, s.
    firmware_limit_s: f64,
    wall_time_s: f64,
    faults: Vec<String>,
    /// Why the recording stopped (`--record`), naming the file.
    #[serde(skip_serializing_if = "Option::is_none")]
    recording_error: Option<String>,
    cubes: Vec<RigCube>,
}

pub fn run(
    config: &Config,
    args: &SortArgs,
    port: &str,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    headless_only(args)?;
    let sim_only = [
        ("--seed", args.seed.is_some()),
        ("--cubes", args.cubes.is_some()),
        ("--light", args.light.is_some()),
        ("--sim-bias", args.sim_bias.is_some()),
        ("--sim-faults", !args.sim_faults.is_empty()),
    ];
    if let Some((flag, _)) = sim_only.iter().find(|(_, given)| *given) {
        return Err(CommandError::bad_input(format!(
            "{flag} describes the simulator; a real rig (--port) has its own scene"
        )));
    }
    let camera_spec = args.camera.as_deref().ok_or_else(|| {
        CommandError::bad_input("--port needs --camera DEVICE|DIR: the engine needs its eyes")
    })?;
    let origin = Instant::now();
    let clock: Clock =
        Arc::new(move || u64::try_from(origin.elapsed().as_millis()).unwrap_or(u64::MAX));
    let period_ms = 1000 / u64::from(config.camera.fps.max(1));
    let source = crate::camera::open_spec(camera_spec, &config.camera, period_ms)
        .map_err(|e| CommandError::bad_input(format!("--camera {camera_spec}: {e}")))?;
    let camera = CameraFeed::spawn(source, Duration::from_millis(period_ms), clock.clone())
        .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    let bus = match connect(config, args, port) {
        Ok(bus) => bus,
        Err(e) => {
            // The report of a run that never started: what went wrong, nothing seen.
            let fault = format!("connect: {e}");
            let engine = Engine::new(config, args.motion, args.max_retries);
            let mut report = report(&engine, port, camera_spec, 0, origin);
            report.faults.push(fault.clone());
            write_out(out, &report_text(&report, args.json)?)?;
            return Err(CommandError::new(ExitCode::Fault, fault).with_source(e));
        }
    };
    let mut rig = SerialRunRig {
        bus,
        camera,
        clock,
        time_scale: args.time_scale.factor(),
    };
    let mut recorder = match &args.record {
        Some(dir) => Some(
            Recorder::create(dir, &config_text(config)?)
                .map_err(|e| CommandError::bad_input(e.to_string()).with_source(e))?,
        ),
        None => None,
    };
    let mut eyes = crate::sort::eyes::VisionEyes::new(config)
        .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    let gate = Gate::from_config(config);
    let mut engine = Engine::new(config, args.motion, args.max_retries);
    let driven = drive(
        &mut engine,
        &mut rig,
        &gate,
        &mut eyes,
        recorder.as_mut(),
        &mut |_, _| {},
    );
    let mut report = report(&engine, port, camera_spec, driven.firmware_limit_ms, origin);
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

/// Opens the port once (the Uno resets), clears its hang-up-on-close flag so that a later
/// one-shot `visarm arm` does not reset the board again, and waits for the banner.
fn connect(
    config: &Config,
    args: &SortArgs,
    port: &str,
) -> Result<ServoBus<RecordingTransport<SerialTransport>>, BusError> {
    let transport = SerialTransport::from_config(port, &config.serial)?;
    transport.clear_hang_up_on_close()?;
    ServoBus::open(
        RecordingTransport::new(transport),
        BusSettings::from_config(config).with_time_scale(args.time_scale.factor()),
    )
}

fn report(
    engine: &Engine,
    port: &str,
    camera: &str,
    firmware_limit_ms: u64,
    origin: Instant,
) -> RigReport {
    let cubes: Vec<RigCube> = engine
        .cubes()
        .all()
        .iter()
        .map(|r| {
            let result = match &r.status {
                CubeStatus::Placed => "placed",
                CubeStatus::Skipped(_) => "skipped",
                CubeStatus::Failed => "failed",
                _ => "left",
            };
            RigCube {
                color: r.last_seen.color.clone(),
                attempts: r.attempts,
                result,
                reason: r
                    .gave_up_reason()
                    .or_else(|| left_reason(&r.status, engine.state())),
            }
        })
        .collect();
    let count = |what: &str| cubes.iter().filter(|c| c.result == what).count();
    RigReport {
        port: port.to_string(),
        camera: camera.to_string(),
        cubes_seen: cubes.len(),
        cubes_placed: count("placed"),
        cubes_left: cubes.len() - count("placed"),
        grasp_attempts: engine.grasp_attempts,
        first_try_successes: engine.first_try_successes,
        firmware_limit_s: firmware_limit_ms as f64 / 1000.0,
        wall_time_s: origin.elapsed().as_secs_f64(),
        faults: engine.faults.iter().map(ToString::to_string).collect(),
        recording_error: None,
        cubes,
    }
}

/// Why a cube the engine neither placed nor gave up on is still where it is: every cube left
/// in the report has a reason.
fn left_reason(status: &CubeStatus, state: &EngineState) -> Option<String> {
    let why = match status {
        CubeStatus::Placed | CubeStatus::Skipped(_) | CubeStatus::Failed => return None,
        CubeStatus::Verified => "held in the jaws when the run stopped",
        CubeStatus::Picking => "being picked when the run stopped",
        CubeStatus::Unseen => "not seen in the last survey",
        CubeStatus::Queued => match state {
            EngineState::Faulted(_) => "not picked: a fault stopped the run",
            EngineState::Aborted => "not picked: the run was aborted",
            _ => "not picked before the run ended",
        },
    };
    Some(why.to_string())
}

fn report_text(r: &RigReport, json: bool) -> Result<String, CommandError> {
    if json {
        return serde_json::to_string(r)
            .map(|j| format!("{j}\n"))
            .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()));
    }
    let mut s = format!(
        "{}: placed {} of {} cube(s) seen ({} left)\n\
         grasps: {} attempts, {} first-try successes\n\
         time: {:.1} s wall ({:.1} s the firmware's own limit for its moves)\n",
        r.port,
        r.cubes_placed,
        r.cubes_seen,
        r.cubes_left,
        r.grasp_attempts,
        r.first_try_successes,
        r.wall_time_s,
        r.firmware_limit_s,
    );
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cube_left_on_a_real_rig_has_a_reason() {
        let running = EngineState::Running;
        for status in [
            CubeStatus::Queued,
            CubeStatus::Picking,
            CubeStatus::Verified,
            CubeStatus::Unseen,
        ] {
            assert!(left_reason(&status, &running).is_some(), "{status:?}");
        }
        let faulted = EngineState::Faulted(crate::sort::Fault::Halted(
            crate::servo::BusError::Reset(crate::servo::ResetEvidence::ReadyWhileIdle),
        ));
        let why = left_reason(&CubeStatus::Queued, &faulted).unwrap();
        assert!(why.contains("fault"), "{why}");
        // Placed and given-up cubes speak for themselves.
        assert_eq!(left_reason(&CubeStatus::Placed, &running), None);
        assert_eq!(left_reason(&CubeStatus::Failed, &running), None);
    }
}
