//! IK cost against FK cost in the same run: `cargo bench --bench kinematics`.
//! A fixed-pitch solve is four analytic branches, each checked by one FK; the sweep solves every
//! configured pitch (136 x 4 candidates) and refines the steepest by bisection.

// Benchmarks are test code: a failed setup aborts the run like a failed test, and clippy.toml
// allows unwrap and expect only in #[test] and #[cfg(test)] code, which criterion benches are not.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use visarm::config::Config;
use visarm::kinematics::Arm;

fn kinematics(c: &mut Criterion) {
    let config = Config::load(Path::new("config/visarm.toml")).expect("config");
    let arm = Arm::from_config(&config);
    let survey = config.poses.survey_deg;
    let target = [250.0, 30.0, 50.0];
    let mut group = c.benchmark_group("kinematics");
    group.bench_function("fk_tool_point", |b| {
        b.iter(|| arm.chain.tool(black_box(&survey)))
    });
    group.bench_function("ik_fixed_pitch_4_candidates", |b| {
        b.iter(|| arm.solve(black_box(target), Some(70.0), None))
    });
    group.bench_function("ik_sweep_all_candidates", |b| {
        b.iter(|| arm.solve(black_box(target), None, None))
    });
    group.finish();
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
