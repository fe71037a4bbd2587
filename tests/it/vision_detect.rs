//! Colour detection and board registration on simulated survey frames, against the renderer's
//! ground truth: every cube found with its colour, nothing else, and robot-frame xy within
//! the bounds (mean <= 2 mm, max <= 5 mm), in dim and bright light, with distractors,
//! 6 and 8 cubes, and an assembly bias the model does not know about.

use crate::support::*;
use visarm::config::{Config, JointBiasDeg, RegistrationMethod};
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::render::Renderer;
use visarm::sim::truth::frame_truth;
use visarm::sim::world::World;
use visarm::vision::{FrameReport, VisionPipeline};

pub struct Case {
    pub seed: u64,
    pub cubes: usize,
    pub light: f64,
    pub distractors: bool,
    pub bias: JointBiasDeg,
}

/// Per frame: the report, and for every cube on the table its xy error (mm) when found.
pub struct Outcome {
    pub report: FrameReport,
    pub errors_mm: Vec<f64>,
    pub yaw_errors_deg: Vec<f64>,
    pub missed: Vec<String>,
    pub extra: usize,
}

pub fn bias(base: f64, shoulder: f64, elbow: f64) -> JointBiasDeg {
    JointBiasDeg {
        base,
        shoulder,
        elbow,
        ..Default::default()
    }
}

pub fn run_case(config: &Config, case: &Case) -> Outcome {
    let sim = sim(config);
    let world = World::generate(config, &sim, case.cubes, case.seed).unwrap();
    let q = config.poses.survey_deg;
    let servo = servo_command_deg(config, &q, config.gripper.open_deg);
    let model = ArmModel::from_config(config, &sim).with_bias(case.bias);
    let state = ArmPhysics::new(model, servo, case.seed).settle(servo, false);
    let renderer = Renderer::new(config).unwrap();
    let mut options = sim.render.clone();
    options.light_level = case.light;
    options.distractors = case.distractors;
    let frame = renderer.render(&world, &state, &options, case.seed);
    let skin_gain = case.light.min(1.5);
    let hidden = |px: Option<[f64; 2]>| px.is_some_and(|p| covered_by_hand(&frame, p, skin_gain));
    let truth = frame_truth(&world, &renderer, &q, &state);
    let mut pipeline = VisionPipeline::new(config).unwrap();
    let report = pipeline.process(&frame, &q).unwrap();
    let mut used = vec![false; report.detections.len()];
    let (mut errors_mm, mut yaw_errors_deg, mut missed) = (Vec::new(), Vec::new(), Vec::new());
    let mut excused = 0;
    for cube in truth.cubes.iter().filter(|c| c.place == "table") {
        // The hand distractor is painted over the scene: a cube under it cannot be seen.
        if hidden(cube.pixel) {
            excused += 1;
            continue;
        }
        let best = report
            .detections
            .iter()
            .enumerate()
            .filter(|(i, d)| !used[*i] && d.color == cube.color)
            .filter_map(|(i, d)| {
                let r = d.robot_mm?;
                Some((
                    i,
                    (r[0] - cube.robot_mm[0]).hypot(r[1] - cube.robot_mm[1]),
                    d.yaw_deg,
                ))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((i, e, yaw)) if e < 15.0 => {
                used[i] = true;
                errors_mm.push(e);
                let dy = (yaw - cube.yaw_deg + 45.0).rem_euclid(90.0) - 45.0;
                yaw_errors_deg.push(dy.abs());
            }
            _ => missed.push(format!("{} at {:?}", cube.color, cube.robot_mm)),
        }
    }
    // A detection of a hidden cube's visible rest is neither required nor an error.
    let extra = used.iter().filter(|u| !**u).count().saturating_sub(excused);
    Outcome {
        report,
        errors_mm,
        yaw_errors_deg,
        missed,
        extra,
    }
}

/// Whether the renderer's hand distractor (skin tone, SKIN_BGR in sim/render/distractors.rs)
/// covers part of the cube around `p` (3 % or more of the pixels within 40 px, about the size
/// of a top face): a cube partly under a hand need not be reported.
fn covered_by_hand(frame: &visarm::camera::Frame, p: [f64; 2], gain: f64) -> bool {
    const SKIN_BGR: [f64; 3] = [120.0, 150.0, 205.0];
    const RADIUS: i64 = 40;
    let (mut n, mut skin) = (0, 0);
    for dv in -RADIUS..=RADIUS {
        for du in -RADIUS..=RADIUS {
            let (u, v) = (p[0].round() as i64 + du, p[1].round() as i64 + dv);
            if du * du + dv * dv > RADIUS * RADIUS
                || u < 0
                || v < 0
                || u >= i64::from(frame.width_px)
                || v >= i64::from(frame.height_px)
            {
                continue;
            }
            n += 1;
            let px = frame.pixel(u as u32, v as u32).unwrap();
            if (0..3).all(|c| (f64::from(px[c]) - (SKIN_BGR[c] * gain).min(255.0)).abs() < 25.0) {
                skin += 1;
            }
        }
    }
    n > 0 && skin * 100 >= 3 * n
}

/// The shipped config registering by the ArUco markers, printed by the simulator.
pub fn aruco_config() -> Config {
    let mut config = config();
    config.workspace.method = RegistrationMethod::Aruco;
    config.sim.as_mut().unwrap().render.markers = true;
    config
}

fn check(cases: &[Case]) {
    check_with(&config(), cases, &["tracked", "chessboard"]);
}

fn check_aruco(cases: &[Case]) {
    check_with(&aruco_config(), cases, &["aruco"]);
}

/// Every case: all cubes found with their colour, nothing extra, the board registered in the
/// frame itself by one of `sources`; then the xy error bounds over all cubes.
fn check_with(config: &Config, cases: &[Case], sources: &[&str]) {
    let mut all = Vec::new();
    let mut yaw_max: f64 = 0.0;
    let mut failures = Vec::new();
    let (mut corners_min, mut corners_max) = (usize::MAX, 0);
    for case in cases {
        let o = run_case(config, case);
        corners_min = corners_min.min(o.report.corners_used);
        corners_max = corners_max.max(o.report.corners_used);
        if !o.missed.is_empty()
            || o.extra > 0
            || !o.report.workspace_found
            || !sources.contains(&o.report.pose_source.as_str())
        {
            failures.push(format!(
                "seed {} light {} cubes {}: missed {:?}, {} extra, registration {} ({:?})",
                case.seed,
                case.light,
                case.cubes,
                o.missed,
                o.extra,
                o.report.pose_source,
                o.report.registration_note
            ));
        }
        all.extend(o.errors_mm);
        yaw_max = o.yaw_errors_deg.iter().copied().fold(yaw_max, f64::max);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    let max = all.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} cubes over {} frames: xy error mean {mean:.2} mm, max {max:.2} mm; yaw error max {yaw_max:.1} deg; \
         {corners_min}..{corners_max} corners used",
        all.len(),
        cases.len()
    );
    assert!(mean <= 2.0, "mean xy error {mean:.2} mm");
    assert!(max <= 5.0, "max xy error {max:.2} mm");
    assert!(yaw_max <= 5.0, "max yaw error {yaw_max:.1} deg");
}

/// Seeds 1..=10, six cubes, nominal light, no distractors, no bias.
pub fn nominal_six_cubes() -> Vec<Case> {
    (1..=10)
        .map(|seed| Case {
            seed,
            cubes: 6,
            light: 1.0,
            distractors: false,
            bias: JointBiasDeg::default(),
        })
        .collect()
}

#[test]
fn six_cubes_nominal_light_no_bias_over_ten_seeds() {
    let cases = nominal_six_cubes();
    check(&cases);
}

fn sweep(first_seed: u64, cubes: usize, bias: JointBiasDeg) -> Vec<Case> {
    let lights = [0.6, 0.8, 1.0, 1.2, 1.4];
    (0..10u64)
        .map(|i| Case {
            seed: first_seed + i,
            cubes,
            light: lights[i as usize % lights.len()],
            distractors: true,
            bias,
        })
        .collect()
}

#[test]
fn six_cubes_over_ten_seeds_dim_to_bright_with_distractors_and_bias() {
    check(&sweep(100, 6, bias(2.0, -1.5, 1.0)));
}

#[test]
fn eight_cubes_over_ten_seeds_dim_to_bright_with_distractors_and_bias() {
    check(&sweep(200, 8, bias(-2.0, 1.5, -1.0)));
}

#[test]
fn an_empty_board_is_registered_and_gives_no_detections() {
    let config = config();
    let o = run_case(
        &config,
        &Case {
            seed: 3,
            cubes: 0,
            light: 1.0,
            distractors: true,
            bias: bias(1.0, 1.0, 0.0),
        },
    );
    assert!(o.report.workspace_found);
    // Every one of the 45 inner corners and the rim's dark-square corners (30; the jaws may
    // hide a few of the near rim's).
    assert!(o.report.corners_used >= 45 + 25, "{:?}", o.report);
    assert!(o.report.reprojection_rms_px.unwrap() < 0.5);
    assert!(o.report.detections.is_empty(), "{:?}", o.report.detections);
    // Chosen with a clear lead over every twin shifted by whole squares.
    let check = o.report.pose_check.as_ref().unwrap();
    assert_eq!(check.shift_squares, [0, 0]);
    let lead = check.score - check.runner_up.as_ref().unwrap().score;
    assert!(
        lead >= config.vision.registration.min_score_lead,
        "{check:?}"
    );
}

#[test]
fn aruco_six_cubes_nominal_light_no_bias_over_ten_seeds() {
    let cases = nominal_six_cubes();
    check_aruco(&cases);
}

#[test]
fn aruco_six_cubes_over_ten_seeds_dim_to_bright_with_distractors_and_bias() {
    check_aruco(&sweep(100, 6, bias(2.0, -1.5, 1.0)));
}

#[test]
fn aruco_eight_cubes_over_ten_seeds_dim_to_bright_with_distractors_and_bias() {
    check_aruco(&sweep(200, 8, bias(-2.0, 1.5, -1.0)));
}

#[test]
fn aruco_an_empty_board_is_registered_from_every_marker() {
    let config = aruco_config();
    let o = run_case(
        &config,
        &Case {
            seed: 3,
            cubes: 0,
            light: 1.0,
            distractors: false,
            bias: bias(1.0, 1.0, 0.0),
        },
    );
    assert_eq!(o.report.pose_source, "aruco", "{:?}", o.report);
    let markers = config.workspace.aruco.markers.len();
    assert_eq!(o.report.corners_used, 4 * markers, "{:?}", o.report);
    assert!(
        o.report.reprojection_rms_px.unwrap() < 0.5,
        "{:?}",
        o.report
    );
    assert!(o.report.detections.is_empty(), "{:?}", o.report.detections);
}
