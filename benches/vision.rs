//! The vision stages on one simulated 1280x720 survey frame (6 cubes), and the original's
//! per-colour pipeline on the same frame as the baseline in the same run.

// Benchmarks are test code: a failed setup aborts the run like a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use opencv::prelude::*;
use std::hint::black_box;
use std::path::Path;
use visarm::config::Config;
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::render::Renderer;
use visarm::sim::world::World;
use visarm::vision::VisionPipeline;
use visarm::vision::baseline::OriginalPipeline;
use visarm::vision::grasp::{Expected, GraspChecker};

fn vision(c: &mut Criterion) {
    let config = Config::load(Path::new("config/visarm.toml")).unwrap();
    let sim = config.sim.clone().unwrap();
    let q = config.poses.survey_deg;
    let world = World::generate(&config, &sim, 6, 1).unwrap();
    let servo = servo_command_deg(&config, &q, config.gripper.open_deg);
    let state =
        ArmPhysics::new(ArmModel::from_config(&config, &sim), servo, 1).settle(servo, false);
    let renderer = Renderer::new(&config).unwrap();
    let frame = renderer.render(&world, &state, &sim.render, 1);
    let bgr = frame.to_mat().unwrap();
    let mut gray = opencv::core::Mat::default();
    opencv::imgproc::cvt_color_def(&bgr, &mut gray, opencv::imgproc::COLOR_BGR2GRAY).unwrap();

    let mut pipeline = VisionPipeline::new(&config).unwrap();
    let first = pipeline.register(&gray, &q).unwrap();
    let pose = first.pose.unwrap();
    let fk = pipeline.fk_pose(&q);
    let mask = pipeline
        .workspace_mask(&fk, bgr.cols(), bgr.rows())
        .unwrap();
    let mut original = OriginalPipeline::new(&config, mask).unwrap();

    let mut group = c.benchmark_group("vision_1280x720");
    group.bench_function("baseline_original_per_colour", |b| {
        b.iter(|| black_box(original.detect(&bgr).unwrap()))
    });
    group.bench_function("full_pipeline", |b| {
        b.iter(|| black_box(pipeline.process(&frame, &q).unwrap()))
    });
    group.bench_function("register_from_last_good", |b| {
        b.iter(|| black_box(pipeline.registrar().track(&gray, &pose, false).unwrap()))
    });
    group.bench_function("register_from_fk_with_search", |b| {
        b.iter(|| black_box(pipeline.registrar().track(&gray, &fk, true).unwrap()))
    });
    group.bench_function("colour_detection", |b| {
        b.iter(|| black_box(pipeline.detect(&bgr, Some(pose)).unwrap()))
    });
    let mut grasp = GraspChecker::new(&config).unwrap();
    let expected = Expected {
        color: "red",
        joints_deg: q,
        board: &[],
    };
    group.bench_function("grasp_check", |b| {
        b.iter(|| black_box(grasp.check(&bgr, &expected).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, vision);
criterion_main!(benches);
