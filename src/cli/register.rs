//! `visarm register`: the empty-board registration at the survey pose. On the built-in
//! simulator the arm is moved there through the servo bus and its safety gate and the simulated
//! camera takes the frame; with `--image` a photo taken at the survey pose is registered.
//! Exit 0 when the board is found, 6 when it is not.

use super::values::cube_count;
use super::write_out;
use crate::camera::{Frame, SizeRule, read_image};
use crate::config::{Backend, Config};
use crate::exit::{CommandError, ExitCode};
use crate::servo::{BusError, BusSettings, Gate, ServoBus, Target, Transport};
use crate::sim::backend::{SimOptions, SimRig};
use crate::sim::render::Renderer;
use crate::vision::VisionPipeline;
use crate::vision::survey::{SurveyFix, register_survey};
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct RegisterArgs {
    /// Register this photo, taken at the survey pose, instead of moving the simulated arm
    /// there and taking a frame (the camera's size and calibration).
    #[arg(long, value_name = "FILE")]
    pub image: Option<PathBuf>,
    /// Simulator only: cubes on the board (default 0: the registration wants it empty).
    #[arg(long, value_parser = cube_count, default_value_t = 0)]
    pub cubes: u32,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(
    config: &Config,
    args: &RegisterArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let q = config.poses.survey_deg;
    let frame = match &args.image {
        Some(path) => photo(config, path)?,
        None => survey_frame_on_sim(config, args.cubes)?,
    };
    let fault = |e: crate::vision::VisionError| CommandError::new(ExitCode::Fault, e.to_string());
    let mut pipeline = VisionPipeline::new(config).map_err(fault)?;
    let method = config.workspace.method.name();
    match register_survey(&mut pipeline, &frame, &q).map_err(fault)? {
        Ok(fix) => {
            write_out(out, &report(&fix, args.json)?)?;
            Ok(ExitCode::Ok)
        }
        Err(miss) => {
            if args.json {
                let json = serde_json::json!({
                    "found": false,
                    "method": method,
                    "corners_used": miss.corners_found,
                    "reprojection_rms_px": miss.rms_px,
                    "reason": miss.reason,
                });
                write_out(out, &format!("{json}\n"))?;
            }
            Err(CommandError::new(
                ExitCode::NotFound,
                format!(
                    "the board was not found ({method}): {}; clear the board, check that it is in view and lit, and try again",
                    miss.reason
                ),
            ))
        }
    }
}

fn report(fix: &SurveyFix, json: bool) -> Result<String, CommandError> {
    let outline: Vec<Option<[f64; 2]>> = fix.board_outline_px.to_vec();
    let [x, y, z] = fix.camera_in_board_mm;
    if json {
        let value = serde_json::json!({
            "found": true,
            "method": fix.method.name(),
            "corners_used": fix.fix.corners_used,
            "reprojection_rms_px": fix.fix.rms_px,
            "board_outline_px": outline,
            "camera_in_board_mm": fix.camera_in_board_mm,
            "pose_check": fix.fix.check,
        });
        return Ok(format!("{value}\n"));
    }
    let corners: Vec<String> = outline
        .iter()
        .map(|c| match c {
            Some([u, v]) => format!("({u:.1}, {v:.1})"),
            None => "(behind the camera)".to_string(),
        })
        .collect();
    Ok(format!(
        "board: found ({}, {} corners, reprojection RMS {:.2} px)\n\
         outline (px): {}\n\
         camera in the board frame: ({x:.1}, {y:.1}, {z:.1}) mm\n{}",
        fix.method.name(),
        fix.fix.corners_used,
        fix.fix.rms_px,
        corners.join(" "),
        fix.fix
            .check
            .as_ref()
            .map_or_else(String::new, |c| format!("{c}\n"))
    ))
}

/// The photo at `path`, of the camera's size (checked on its header, before decoding).
fn photo(config: &Config, path: &std::path::Path) -> Result<Frame, CommandError> {
    read_image(path, SizeRule::camera(&config.camera))
        .map_err(|e| CommandError::bad_input(e.to_string()).with_source(e))
}

/// Moves the simulated arm to the survey pose through the bus and the gate, lets it settle
/// (`pick.settle_ms`) and takes a frame with the simulated camera.
fn survey_frame_on_sim(config: &Config, cubes: u32) -> Result<Frame, CommandError> {
    let sim = match (config.backend, &config.sim) {
        (Backend::Sim, Some(sim)) => sim,
        (Backend::Sim, None) => {
            return Err(CommandError::bad_input(
                "backend = \"sim\" needs a [sim] section in the config",
            ));
        }
        (Backend::Serial, _) => {
            return Err(CommandError::bad_input(
                "without --image, register runs on the built-in simulator (backend = \"sim\"): \
                 take a photo at the survey pose and give --image FILE",
            ));
        }
    };
    let mut options = SimOptions::from_sim(sim);
    options.cube_count = cubes as usize;
    let rig = SimRig::new(config, &options).map_err(|e| CommandError::bad_input(e.to_string()))?;
    let mut bus = ServoBus::open(rig, BusSettings::from_config(config)).map_err(bus_fault)?;
    let target = Target {
        joints_deg: config.poses.survey_deg,
        gripper_deg: Some(config.gripper.open_deg),
    };
    let gate = Gate::from_config(config);
    let plan = gate
        .plan(&target, bus.pose().as_ref())
        .map_err(|r| CommandError::new(ExitCode::Refused, r.to_string()))?;
    let moved = bus.move_to(&plan).map_err(bus_fault)?;
    if !moved.completed {
        return Err(CommandError::new(
            ExitCode::Fault,
            "the move to the survey pose stopped before its end",
        ));
    }
    let rig = bus.transport_mut();
    let now = rig.now_ms();
    rig.idle_until(now + config.pick.settle_ms);
    let renderer =
        Renderer::new(config).map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    Ok(bus.transport().snapshot(&renderer, &sim.render, sim.seed))
}

fn bus_fault(e: BusError) -> CommandError {
    let pose = if e.pose_known() {
        ""
    } else {
        " (the arm's pose is now unknown)"
    };
    CommandError::new(ExitCode::Fault, format!("{e}{pose}"))
}
