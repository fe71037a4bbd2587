//! Rendering one 1280x720 frame at the survey pose against baselines measured in the same run:
//! a plain copy of a frame-sized buffer (the memory floor) and the table/board pass alone.

// Benchmarks are test code: a failed setup aborts the run like a failed test, and clippy.toml
// allows unwrap and expect only in #[test] and #[cfg(test)] code, which criterion benches are not.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use visarm::config::Config;
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::render::{RenderOptions, Renderer};
use visarm::sim::world::World;

fn render(c: &mut Criterion) {
    let config = Config::load(Path::new("config/visarm.toml")).unwrap();
    let sim = config.sim.clone().unwrap();
    let world = World::generate(&config, &sim, 6, 1).unwrap();
    let servo = servo_command_deg(&config, &config.poses.survey_deg, config.gripper.open_deg);
    let state =
        ArmPhysics::new(ArmModel::from_config(&config, &sim), servo, 1).settle(servo, false);
    let renderer = Renderer::new(&config).unwrap();
    let options = sim.render.clone();
    let with_distractors = RenderOptions {
        distractors: true,
        ..options.clone()
    };
    let source = renderer.render(&world, &state, &options, 1).bgr;

    let mut group = c.benchmark_group("frame_1280x720");
    group.bench_function("baseline_copy", |b| b.iter(|| black_box(source.clone())));
    group.bench_function("table_only", |b| {
        b.iter(|| black_box(renderer.render_table_only(&world, &state, &options)))
    });
    let mut seed = 0u64;
    group.bench_function("full_render", |b| {
        b.iter(|| {
            seed += 1;
            black_box(renderer.render(&world, &state, &options, seed))
        })
    });
    group.bench_function("full_render_distractors", |b| {
        b.iter(|| {
            seed += 1;
            black_box(renderer.render(&world, &state, &with_distractors, seed))
        })
    });
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
