//! `visarm bench vision`: the per-frame vision pipeline (registration included) against the
//! original's per-colour pipeline, on the same simulated 1280x720 survey frames in one run.

use super::write_out;
use crate::camera::Frame;
use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use crate::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use crate::sim::render::Renderer;
use crate::sim::world::World;
use crate::vision::VisionPipeline;
use crate::vision::baseline::OriginalPipeline;
use crate::vision::pipeline::frame_mat;
use std::io::Write;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

#[derive(Debug, clap::Subcommand)]
pub enum BenchWhat {
    /// Vision pipeline vs the original's, median ms per frame.
    Vision(VisionBenchArgs),
}

#[derive(Debug, clap::Args)]
pub struct VisionBenchArgs {
    /// Distinct simulated scenes (6 cubes each).
    #[arg(long, default_value_t = 10)]
    pub frames: u32,
    /// Timed runs of each frame through each pipeline.
    #[arg(long, default_value_t = 5)]
    pub repeats: u32,
    #[arg(long)]
    pub json: bool,
}

pub fn run(
    config: &Config,
    args: &BenchArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    match &args.what {
        BenchWhat::Vision(a) => vision(config, a, out),
    }
}

fn vision(
    config: &Config,
    args: &VisionBenchArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let fault = |e: &dyn std::fmt::Display| CommandError::new(ExitCode::Fault, e.to_string());
    let sim = config.sim.as_ref().ok_or_else(|| {
        CommandError::bad_input(
            "the benchmark renders its frames: the config needs a [sim] section",
        )
    })?;
    if args.frames == 0 || args.repeats == 0 {
        return Err(CommandError::bad_input(
            "--frames and --repeats must be at least 1",
        ));
    }
    let q = config.poses.survey_deg;
    let renderer = Renderer::new(config).map_err(|e| fault(&e))?;
    let options = sim.render.clone();
    let servo = servo_command_deg(config, &q, config.gripper.open_deg);
    let mut frames: Vec<Frame> = Vec::new();
    for seed in 1..=u64::from(args.frames) {
        let world = World::generate(config, sim, 6, seed).map_err(|e| fault(&e))?;
        let state =
            ArmPhysics::new(ArmModel::from_config(config, sim), servo, seed).settle(servo, false);
        frames.push(renderer.render(&world, &state, &options, seed));
    }
    let mut pipeline = VisionPipeline::new(config).map_err(|e| fault(&e))?;
    let (w, h) = (
        config.camera.width_px as i32,
        config.camera.height_px as i32,
    );
    let mask = pipeline
        .workspace_mask(&pipeline.fk_pose(&q), w, h)
        .map_err(|e| fault(&e))?;
    let mut original = OriginalPipeline::new(config, mask).map_err(|e| fault(&e))?;

    let (mut ours, mut theirs, mut register, mut detect, mut plain) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut found = 0;
    for frame in &frames {
        for _ in 0..args.repeats {
            let t = Instant::now();
            let report = pipeline.process(frame, &q).map_err(|e| fault(&e))?;
            ours.push(ms(t));
            found += report.detections.len();
            // The two stages on their own.
            let bgr = frame_mat(frame).map_err(|e| fault(&e))?;
            let t = Instant::now();
            let mut gray = opencv::core::Mat::default();
            crate::vision::gray::gray_into(&frame.bgr, w, h, &mut gray).map_err(|e| fault(&e))?;
            let reg = pipeline.register(&gray, &q).map_err(|e| fault(&e))?;
            register.push(ms(t));
            let t = Instant::now();
            pipeline.detect(&bgr, reg.pose).map_err(|e| fault(&e))?;
            detect.push(ms(t));
            // The same detections the plain way: every stage over the whole board rectangle.
            let t = Instant::now();
            pipeline
                .detect_full_region(&bgr, reg.pose)
                .map_err(|e| fault(&e))?;
            plain.push(ms(t));

            let t = Instant::now();
            let bgr = frame.to_mat().map_err(|e| fault(&e))?;
            original.detect(&bgr).map_err(|e| fault(&e))?;
            theirs.push(ms(t));
        }
    }
    let (a, b) = (median(&mut ours), median(&mut theirs));
    let (r, d, p) = (
        median(&mut register),
        median(&mut detect),
        median(&mut plain),
    );
    let runs = frames.len() * args.repeats as usize;
    let text = if args.json {
        format!(
            "{}\n",
            serde_json::json!({
                "pipeline_ms_median": a,
                "baseline_ms_median": b,
                "speedup": b / a,
                "registration_ms_median": r,
                "detection_ms_median": d,
                "full_region_detection_ms_median": p,
                "detect_threads": config.vision.detect_threads,
                "frames": frames.len(),
                "runs": runs,
            })
        )
    } else {
        format!(
            "{} frames x {} runs, 1280x720, 6 cubes ({} detections per run on average)\n\
             pipeline  {a:.2} ms median (registration {r:.2} ms, colour detection {d:.2} ms on {} threads; \
             the same over the whole board rectangle: {p:.2} ms)\n\
             baseline  {b:.2} ms median (the original: per colour undistort, CLAHE, mask, threshold, filter, contours)\n\
             speedup   {:.1}x\n",
            frames.len(),
            args.repeats,
            found as f64 / runs as f64,
            config.vision.detect_threads,
            b / a
        )
    };
    write_out(out, &text)?;
    Ok(ExitCode::Ok)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}
