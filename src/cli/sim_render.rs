//! `visarm sim render`: one camera frame of a random scene and its ground truth.

use super::values::{BiasOverrides, JointList, cube_count, light_level};
use super::write_out;
use crate::config::Config;
use crate::exit::{CommandError, ExitCode};
use crate::files::write_replacing;
use crate::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use crate::sim::render::Renderer;
use crate::sim::truth::frame_truth;
use crate::sim::world::World;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Scene and noise seed (default: sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Number of cubes on the board (default: sim.cube_count).
    #[arg(long, value_parser = cube_count)]
    pub cubes: Option<u32>,
    /// Directory to write frame.png and truth.json into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Light level, 1.0 nominal (default: sim.render.light_level).
    #[arg(long, value_name = "F", value_parser = light_level)]
    pub light: Option<f64>,
    /// Commanded DH joint angles q1,..,q5 in degrees (default: the survey pose).
    #[arg(long, allow_hyphen_values = true, value_name = "DEG,..")]
    pub joints: Option<JointList>,
    /// Assembly bias overrides, joint=deg (e.g. base=6,shoulder=-2).
    #[arg(
        long = "sim-bias",
        allow_hyphen_values = true,
        value_name = "JOINT=DEG,.."
    )]
    pub sim_bias: Option<BiasOverrides>,
}

pub fn run(
    config: &Config,
    args: &RenderArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    let sim = config.sim.as_ref().ok_or_else(|| {
        CommandError::bad_input(
            "the config has no [sim] section: copy it from the shipped config/visarm.toml",
        )
    })?;
    let seed = args.seed.unwrap_or(sim.seed);
    let cubes = args.cubes.unwrap_or(sim.cube_count);
    let mut options = sim.render.clone();
    if let Some(light) = args.light {
        options.light_level = light;
    }
    let [.., survey_q5] = config.poses.survey_deg;
    let q = args
        .joints
        .map_or(config.poses.survey_deg, |list| list.resolve(survey_q5));
    super::values::within_soft_limits(config, "--joints", &q)?;
    let bias = args
        .sim_bias
        .as_ref()
        .map_or(sim.arm.bias_deg, |o| o.apply(sim.arm.bias_deg));

    let world = World::generate(config, sim, cubes as usize, seed)
        .map_err(|e| CommandError::bad_input(e.to_string()))?;
    let servo = servo_command_deg(config, &q, config.gripper.open_deg);
    let mut arm = ArmPhysics::new(
        ArmModel::from_config(config, sim).with_bias(bias),
        servo,
        seed,
    );
    let state = arm.settle(servo, false);
    let renderer =
        Renderer::new(config).map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    let frame = renderer.render(&world, &state, &options, seed);
    let truth = frame_truth(&world, &renderer, &q, &state);

    let fault = |what: &str, e: &dyn std::fmt::Display| {
        CommandError::new(ExitCode::Fault, format!("{what}: {e}"))
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| fault(&format!("cannot create {}", args.out.display()), &e))?;
    let png = args.out.join("frame.png");
    let mat = frame
        .to_mat()
        .map_err(|e| fault("cannot convert the frame", &e))?;
    // Encoded in memory and renamed into place: OpenCV's imwrite and fs::write would write
    // through a link planted at the name.
    let mut encoded = opencv::core::Vector::<u8>::new();
    let ok = opencv::imgcodecs::imencode(".png", &mat, &mut encoded, &opencv::core::Vector::new())
        .map_err(|e| fault(&format!("cannot encode {}", png.display()), &e))?;
    if !ok {
        return Err(CommandError::new(
            ExitCode::Fault,
            format!("cannot encode {}", png.display()),
        ));
    }
    write_replacing(&png, encoded.as_slice())
        .map_err(|e| fault(&format!("cannot write {}", png.display()), &e))?;
    let json_path = args.out.join("truth.json");
    let json =
        serde_json::to_string_pretty(&truth).map_err(|e| fault("cannot encode the truth", &e))?;
    write_replacing(&json_path, (json + "\n").as_bytes())
        .map_err(|e| fault(&format!("cannot write {}", json_path.display()), &e))?;
    write_out(
        out,
        &format!(
            "wrote {} ({}x{}) and {}: {} cubes, seed {seed}, light {}\n",
            png.display(),
            frame.width_px,
            frame.height_px,
            json_path.display(),
            truth.cubes.len(),
            options.light_level
        ),
    )?;
    Ok(ExitCode::Ok)
}
