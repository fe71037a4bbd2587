//! The colour detection's fast path (labels computed only where a class is possible, the
//! filters run only in boxes around each class's pixels) gives exactly the detections of the
//! plain path, every stage over the board's whole bounding rectangle with OpenCV's own HSV,
//! CLAHE, median and opening: on simulated scenes with 1 to 12 cubes, light 0.5 to 1.5,
//! distractors and joint biases, with the frame's own board pose, FK's and none; and on one
//! thread exactly what it gives on several.

use crate::support::*;
use crate::vision_detect::bias;
use visarm::config::{Config, JointBiasDeg, PositionMethod};
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::render::Renderer;
use visarm::sim::world::World;
use visarm::vision::{Detection, VisionPipeline};

/// Detections in a fixed order, as text (a NaN pixel equals itself there).
fn sorted(mut d: Vec<Detection>) -> Vec<String> {
    d.sort_by(|a, b| {
        a.color
            .cmp(&b.color)
            .then(a.pixel[0].total_cmp(&b.pixel[0]))
            .then(a.pixel[1].total_cmp(&b.pixel[1]))
    });
    d.iter().map(|d| format!("{d:?}")).collect()
}

fn compare(
    config: &Config,
    seed: u64,
    cubes: usize,
    light: f64,
    distractors: bool,
    b: JointBiasDeg,
) -> usize {
    let sim = sim(config);
    let world = World::generate(config, &sim, cubes, seed).unwrap();
    let q = config.poses.survey_deg;
    let servo = servo_command_deg(config, &q, config.gripper.open_deg);
    let model = ArmModel::from_config(config, &sim).with_bias(b);
    let state = ArmPhysics::new(model, servo, seed).settle(servo, false);
    let mut options = sim.render.clone();
    options.light_level = light;
    options.distractors = distractors;
    let frame = Renderer::new(config)
        .unwrap()
        .render(&world, &state, &options, seed);
    let mut pipeline = VisionPipeline::new(config).unwrap();
    let report = pipeline.process(&frame, &q).unwrap();
    let bgr = frame.to_mat().unwrap();
    let fk = pipeline.fk_pose(&q);
    let mut one_thread = config.clone();
    one_thread.vision.detect_threads = 1;
    let mut single = VisionPipeline::new(&one_thread).unwrap();
    // The whole frame too: threads change nothing, not the pose, its check or a digit of the
    // RMS.
    assert_eq!(
        format!("{:?}", single.process(&frame, &q).unwrap()),
        format!("{report:?}"),
        "seed {seed}: threads, the whole frame"
    );
    let mut found = 0;
    for (what, pose) in [
        ("frame's pose", pipeline.last_good()),
        ("FK's pose", Some(fk)),
        ("no pose", None),
    ] {
        let fast = pipeline.detect(&bgr, pose).unwrap();
        // Threads change nothing, not even the order.
        let alone = single.detect(&bgr, pose).unwrap();
        assert_eq!(
            format!("{fast:?}"),
            format!("{alone:?}"),
            "seed {seed}, {what}: threads"
        );
        let fast = sorted(fast);
        let plain = sorted(pipeline.detect_full_region(&bgr, pose).unwrap());
        assert_eq!(
            fast, plain,
            "seed {seed}, {cubes} cubes, light {light}, distractors {distractors}, {what}"
        );
        found += fast.len();
    }
    // The whole pipeline's detections are the fast path's (a crowded board may go
    // unregistered: FK's pose above still covered it).
    let pose = report
        .workspace_found
        .then(|| pipeline.last_good())
        .flatten();
    let plain = pipeline.detect_full_region(&bgr, pose).unwrap();
    assert_eq!(
        sorted(report.detections),
        sorted(plain),
        "seed {seed}: the whole pipeline"
    );
    found
}

#[test]
fn fast_and_plain_detection_agree_from_one_to_twelve_cubes_dim_to_bright() {
    let config = config();
    let lights = [0.5, 0.75, 1.0, 1.25, 1.5];
    let mut found = 0;
    for cubes in 1..=12usize {
        let seed = 300 + cubes as u64;
        let light = lights[cubes % lights.len()];
        let b = if cubes % 3 == 0 {
            bias(2.0, -1.5, 1.0)
        } else {
            JointBiasDeg::default()
        };
        found += compare(&config, seed, cubes, light, cubes % 2 == 0, b);
    }
    assert!(found > 100, "{found} detections compared");
}

#[test]
fn fast_and_plain_detection_agree_with_equation_16_positions() {
    let mut config = config();
    config.vision.position_method = PositionMethod::Eq16;
    let mut found = 0;
    for (seed, cubes, light) in [(401u64, 6usize, 0.6), (402, 9, 1.4)] {
        found += compare(&config, seed, cubes, light, true, JointBiasDeg::default());
    }
    assert!(found > 20, "{found} detections compared");
}
