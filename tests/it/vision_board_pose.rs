//! The board pose is right or refused, never confidently wrong: simulated survey frames of an
//! uncompensated arm (joint biases up to 8 deg and no offset), 0-12 cubes, dim to bright light,
//! distractors; every registered pose is checked against the renderer's truth.

use crate::support::*;
use nalgebra::Point3;
use visarm::config::{Config, JointBiasDeg};
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::render::Renderer;
use visarm::sim::world::World;
use visarm::vision::VisionPipeline;
use visarm::vision::geometry::BoardPose;
use visarm::workspace::BoardGeometry;

/// A registered pose this far from the truth at any board corner is wrong, mm.
const WRONG_MM: f64 = 3.0;

pub struct Scene {
    pub seed: u64,
    pub cubes: usize,
    pub light: f64,
    pub distractors: bool,
    pub bias: JointBiasDeg,
}

/// What registration made of one scene.
#[derive(Debug)]
pub enum Verdict {
    /// Registered in this frame, this far from the truth at the worst board corner, mm.
    Registered { error_mm: f64, source: String },
    /// No pose, with the reason.
    Refused(String),
}

/// Renders `scene` at the survey pose, registers it with a fresh pipeline (no earlier pose),
/// and compares the pose with the truth at the board's four outer corners.
pub fn register_scene(config: &Config, scene: &Scene) -> Verdict {
    let sim = sim(config);
    let world = World::generate(config, &sim, scene.cubes, scene.seed).unwrap();
    let q = config.poses.survey_deg;
    let servo = servo_command_deg(config, &q, config.gripper.open_deg);
    let model = ArmModel::from_config(config, &sim).with_bias(scene.bias);
    let state = ArmPhysics::new(model, servo, scene.seed).settle(servo, false);
    let renderer = Renderer::new(config).unwrap();
    let mut options = sim.render.clone();
    options.light_level = scene.light;
    options.distractors = scene.distractors;
    let frame = renderer.render(&world, &state, &options, scene.seed);
    let truth: BoardPose = renderer.camera_pose(&state.joints_deg).inverse()
        * BoardGeometry::from_config(&config.board).to_robot;
    let mut pipeline = VisionPipeline::new(config).unwrap();
    let report = pipeline.process(&frame, &q).unwrap();
    let Some(pose) = pipeline.last_good() else {
        return Verdict::Refused(report.registration_note.unwrap_or_default());
    };
    let error_mm = pipeline
        .board
        .outline(0.0)
        .iter()
        .map(|c: &Point3<f64>| ((pose * c) - (truth * c)).norm())
        .fold(0.0, f64::max);
    Verdict::Registered {
        error_mm,
        source: report.pose_source,
    }
}

fn bias(base: f64, shoulder: f64, elbow: f64, wrist_pitch: f64) -> JointBiasDeg {
    JointBiasDeg {
        base,
        shoulder,
        elbow,
        wrist_pitch,
        ..Default::default()
    }
}

/// Biases of a newly assembled arm: 4-8 deg on one or more joints, both signs.
fn new_arm_biases() -> Vec<JointBiasDeg> {
    vec![
        bias(6.0, 0.0, 0.0, 0.0),
        bias(-6.0, 0.0, 0.0, 0.0),
        bias(0.0, 6.0, 0.0, 0.0),
        bias(0.0, -8.0, 0.0, 0.0),
        bias(0.0, 0.0, 8.0, 0.0),
        bias(0.0, 0.0, -6.0, 0.0),
        bias(0.0, 0.0, 0.0, 8.0),
        bias(0.0, 0.0, 0.0, -8.0),
        bias(4.0, -4.0, 4.0, 0.0),
        bias(-5.0, 5.0, 0.0, -5.0),
        bias(8.0, 0.0, -4.0, 4.0),
        bias(-4.0, -6.0, 6.0, 6.0),
    ]
}

/// Scenes over seeds, biases, cube counts and light: the hard cases of registration.
fn scenes(seeds: std::ops::RangeInclusive<u64>) -> Vec<Scene> {
    let biases = new_arm_biases();
    let mut out = Vec::new();
    for seed in seeds {
        for (n, b) in biases.iter().enumerate() {
            let k = seed as usize + n;
            out.push(Scene {
                seed: seed * 100 + n as u64,
                cubes: [0, 1, 3, 6, 9, 12][k % 6],
                light: [0.5, 0.8, 1.0, 1.2, 1.5][k % 5],
                distractors: k.is_multiple_of(3),
                bias: *b,
            });
        }
    }
    out
}

fn describe(s: &Scene) -> String {
    format!(
        "seed {} cubes {} light {} distractors {} bias {:?}",
        s.seed, s.cubes, s.light, s.distractors, s.bias
    )
}

/// Registers every scene of `seeds`: never a pose more than `WRONG_MM` off; the counts and
/// the refusals' reasons printed.
fn right_or_refused(seeds: std::ops::RangeInclusive<u64>) {
    let config = config();
    let (mut right, mut refused, mut wrong) = (0, Vec::new(), Vec::new());
    for scene in scenes(seeds) {
        match register_scene(&config, &scene) {
            Verdict::Registered { error_mm, source } if error_mm > WRONG_MM => wrong.push(format!(
                "{}: {source} {error_mm:.1} mm off",
                describe(&scene)
            )),
            Verdict::Registered { .. } => right += 1,
            Verdict::Refused(why) => refused.push(format!("{}: {why}", describe(&scene))),
        }
    }
    eprintln!(
        "{right} right, {} refused, {} wrong\nrefused:\n{}",
        refused.len(),
        wrong.len(),
        refused.join("\n"),
    );
    assert!(wrong.is_empty(), "confidently wrong:\n{}", wrong.join("\n"));
    // Refusing everything would pass the line above: most of these views do show the board.
    assert!(
        right >= 2 * refused.len(),
        "{right} right, {} refused",
        refused.len()
    );
}

// One test per seed, so the scenes render in parallel and each test stays short.
#[test]
fn a_biased_arm_s_board_pose_is_right_or_refused_never_wrong_seed_1() {
    right_or_refused(1..=1);
}

#[test]
fn a_biased_arm_s_board_pose_is_right_or_refused_never_wrong_seed_2() {
    right_or_refused(2..=2);
}

#[test]
fn a_biased_arm_s_board_pose_is_right_or_refused_never_wrong_seed_3() {
    right_or_refused(3..=3);
}

/// `visarm detect --json` on `image`, with `--joints` when given: exit code, JSON, stderr.
fn detect(image: &std::path::Path, joints: Option<&str>) -> (i32, serde_json::Value, String) {
    let mut cmd = assert_cmd::Command::cargo_bin("visarm").unwrap();
    cmd.args(["detect", "--json", "--image"]).arg(image);
    if let Some(j) = joints {
        cmd.args(["--joints", j]);
    }
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let json =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("no JSON ({e}): {stderr}"));
    (out.status.code().unwrap(), json, stderr)
}

#[test]
fn detect_says_which_prior_it_used_and_warns_when_the_board_is_far_from_it() {
    let dir = tempfile::tempdir().unwrap();
    // A frame taken with the base turned 12 deg away from the survey pose.
    let joints = "6,29,77,90,-10";
    assert_cmd::Command::cargo_bin("visarm")
        .unwrap()
        .args([
            "sim", "render", "--seed", "3", "--cubes", "4", "--joints", joints, "--out",
        ])
        .arg(dir.path())
        .assert()
        .success();
    let image = dir.path().join("frame.png");

    let (code, told, stderr) = detect(&image, Some(joints));
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(told["prior"]["from"], "--joints", "{told}");
    assert_eq!(told["workspace_found"], true, "{told}");
    let near = told["prior"]["board_offset_px"].as_f64().unwrap();
    assert!(
        near < 40.0,
        "with the right joints the board is near its prediction: {near}"
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    assert!(told["prior"].get("warning").is_none(), "{told}");
    assert!(
        told["pose_check"]["hypotheses"].as_u64().unwrap() > 1,
        "{told}"
    );

    let (code, guessed, stderr) = detect(&image, None);
    assert_eq!(
        guessed["prior"]["from"], "the survey pose (no --joints)",
        "{guessed}"
    );
    let radius = config().vision.registration.search_radius_px;
    match code {
        // Found anyway: then far from the survey pose's prediction, and said so.
        0 => {
            let far = guessed["prior"]["board_offset_px"].as_f64().unwrap();
            assert!(far > radius, "{far} px");
            assert!(stderr.contains("warning: the board sits"), "{stderr}");
            let said = guessed["prior"]["warning"].as_str().unwrap();
            assert!(said.starts_with("the board sits"), "{guessed}");
            assert!(said.contains("the survey pose (no --joints)"), "{said}");
        }
        // Or refused with the reason, never a wrong board.
        6 => assert_eq!(guessed["workspace_found"], false, "{guessed}"),
        other => panic!("exit {other}: {stderr}"),
    }
}

#[test]
fn the_last_good_pose_is_used_only_while_the_board_model_still_fits_the_frame() {
    let config = config();
    let q = config.poses.survey_deg;
    let (_, _, _, empty) = survey_frame(&config, 0, 4);
    let mut pipeline = VisionPipeline::new(&config).unwrap();
    visarm::vision::survey::register_survey(&mut pipeline, &empty, &q)
        .unwrap()
        .expect("the empty board registers");
    // The same view: tracked from the last good pose and judged afresh.
    let again = pipeline.process(&empty, &q).unwrap();
    assert!(again.workspace_found, "{again:?}");
    // A frame with no board in it (the camera covered): the last good pose does not fit it,
    // and is not handed on as the board's.
    let blank = visarm::camera::Frame {
        width_px: config.camera.width_px,
        height_px: config.camera.height_px,
        bgr: vec![90; (config.camera.width_px * config.camera.height_px * 3) as usize],
        seq: 1,
        timestamp_ms: 0,
    };
    let report = pipeline.process(&blank, &q).unwrap();
    assert!(!report.workspace_found, "{report:?}");
    assert_eq!(report.pose_source, "none");
    let note = report.registration_note.unwrap();
    assert!(note.contains("no longer fits"), "{note}");
}

#[test]
fn a_board_crowded_with_twelve_cubes_is_registered_and_right() {
    let config = config();
    let mut failures = Vec::new();
    for seed in 1..=8u64 {
        let scene = Scene {
            seed: 40 + seed,
            cubes: 12,
            light: [0.6, 1.0, 1.4][seed as usize % 3],
            distractors: seed % 2 == 0,
            bias: bias(
                [0.0, 1.5, -1.5][seed as usize % 3],
                [0.0, -1.0, 1.0][seed as usize % 3],
                0.0,
                0.0,
            ),
        };
        match register_scene(&config, &scene) {
            Verdict::Registered { error_mm, .. } if error_mm <= WRONG_MM => {}
            other => failures.push(format!("{}: {other:?}", describe(&scene))),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
