//! Scenes of the simulator for the sim and vision tests: the arm settled at a pose, a rendered
//! survey frame (in-process, or as a folder camera through `visarm sim render`), and OpenCV's
//! view of a frame (grey, HSV, the chessboard's corners).

use super::{BIN, CONFIG};
use opencv::core::{Mat, Point2f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use std::process::Command;
use visarm::camera::Frame;
use visarm::config::{Config, Sim};
use visarm::sim::arm_model::{ArmModel, ArmPhysics, TrueArmState, servo_command_deg};
use visarm::sim::render::Renderer;
use visarm::sim::world::World;

pub fn sim(config: &Config) -> Sim {
    config.sim.clone().expect("the shipped config has [sim]")
}

/// The arm settled at joints `q` (commanded through the config's offsets), gripper open.
pub fn settled(config: &Config, sim: &Sim, q: &[f64; 5], seed: u64) -> TrueArmState {
    let servo = servo_command_deg(config, q, config.gripper.open_deg);
    let mut arm = ArmPhysics::new(ArmModel::from_config(config, sim), servo, seed);
    arm.settle(servo, false)
}

/// One frame of a seeded scene at the survey pose.
pub fn survey_frame(
    config: &Config,
    cubes: usize,
    seed: u64,
) -> (World, TrueArmState, Renderer, Frame) {
    let sim = sim(config);
    let world = World::generate(config, &sim, cubes, seed).unwrap();
    let state = settled(config, &sim, &config.poses.survey_deg, seed);
    let renderer = Renderer::new(config).unwrap();
    let frame = renderer.render(&world, &state, &sim.render, seed);
    (world, state, renderer, frame)
}

pub fn gray(frame: &Frame) -> Mat {
    let mut g = Mat::default();
    opencv::imgproc::cvt_color_def(
        &frame.to_mat().unwrap(),
        &mut g,
        opencv::imgproc::COLOR_BGR2GRAY,
    )
    .unwrap();
    g
}

/// OpenCV's chessboard corners (refined with a 5x5 cornerSubPix window), if it finds the board.
pub fn find_board(frame: &Frame, pattern: (u32, u32)) -> Option<Vec<[f64; 2]>> {
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    let g = gray(frame);
    let mut corners = Vector::<Point2f>::new();
    let size = Size::new(pattern.0 as i32, pattern.1 as i32);
    let flags =
        opencv::calib3d::CALIB_CB_ADAPTIVE_THRESH | opencv::calib3d::CALIB_CB_NORMALIZE_IMAGE;
    if !opencv::calib3d::find_chessboard_corners(&g, size, &mut corners, flags).unwrap() {
        return None;
    }
    let criteria = TermCriteria::new(
        opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
        100,
        1e-4,
    )
    .unwrap();
    opencv::imgproc::corner_sub_pix(
        &g,
        &mut corners,
        Size::new(5, 5),
        Size::new(-1, -1),
        criteria,
    )
    .unwrap();
    Some(
        corners
            .iter()
            .map(|p| [f64::from(p.x), f64::from(p.y)])
            .collect(),
    )
}

/// HSV (OpenCV scale) of every pixel of a frame.
pub fn hsv(frame: &Frame) -> Mat {
    let mut out = Mat::default();
    opencv::imgproc::cvt_color_def(
        &frame.to_mat().unwrap(),
        &mut out,
        opencv::imgproc::COLOR_BGR2HSV,
    )
    .unwrap();
    out
}

/// Whether an HSV pixel lies in any window of colour class `name`.
pub fn in_class(config: &Config, name: &str, hsv: [u8; 3]) -> bool {
    config.colors[name].hsv.iter().any(|w| {
        (w.h[0]..=w.h[1]).contains(&hsv[0])
            && (w.s[0]..=w.s[1]).contains(&hsv[1])
            && (w.v[0]..=w.v[1]).contains(&hsv[2])
    })
}

pub fn hsv_at(hsv: &Mat, u: i32, v: i32) -> [u8; 3] {
    let p = hsv.at_2d::<opencv::core::Vec3b>(v, u).unwrap();
    [p[0], p[1], p[2]]
}

/// A folder holding one simulated survey frame (`visarm sim render`: `frame.png` and
/// `truth.json`) of the scene `seed` with `cubes` cubes, for a folder camera.
pub fn survey_frame_dir(seed: u64, cubes: u32) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(BIN)
        .args(["--config", CONFIG, "sim", "render"])
        .args(["--seed", &seed.to_string(), "--cubes", &cubes.to_string()])
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    dir
}
