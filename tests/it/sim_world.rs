//! Scene generation: cubes fully on the board, apart, coloured from the config, seeded.

use crate::support::*;
use nalgebra::Point3;
use visarm::sim::world::{CubePlace, World};

#[test]
fn cubes_lie_fully_on_the_board_apart_and_flat() {
    let config = config();
    let sim = sim(&config);
    for seed in 0..20 {
        let world = World::generate(&config, &sim, 12, seed).unwrap();
        assert_eq!(world.cubes.len(), 12);
        let half = sim.cube_size_mm / 2.0;
        let from_robot = world.board.to_robot.inverse();
        for c in &world.cubes {
            assert_eq!(c.place, CubePlace::Table);
            assert!((c.pose.translation.vector.z - half).abs() < 1e-9);
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let corner = c.pose * Point3::new(a * half, b * half, -half);
                let on_board = from_robot * corner;
                assert!(
                    world.board.contains_board_xy(on_board.x, on_board.y),
                    "seed {seed}: corner {corner} off the board"
                );
            }
        }
        for (i, a) in world.cubes.iter().enumerate() {
            for b in &world.cubes[i + 1..] {
                let d = (a.pose.translation.vector - b.pose.translation.vector).norm();
                assert!(
                    d >= sim.cube_size_mm + sim.cube_gap_mm - 1e-9,
                    "seed {seed}: cubes {d:.1} mm apart"
                );
            }
        }
    }
}

#[test]
fn colours_come_from_the_config_and_yaws_vary() {
    let config = config();
    let sim = sim(&config);
    let world = World::generate(&config, &sim, 8, 3).unwrap();
    for name in config.colors.keys() {
        assert_eq!(
            world.cubes.iter().filter(|c| &c.color == name).count(),
            2,
            "{name}"
        );
    }
    let yaws: Vec<f64> = world.cubes.iter().map(|c| c.yaw_deg()).collect();
    assert!(yaws.iter().any(|y| (y - yaws[0]).abs() > 5.0), "{yaws:?}");
    // A bin per colour.
    assert_eq!(world.bins.len(), config.colors.len());
    // Paint stays inside the class's window.
    for c in &world.cubes {
        let w = config.colors[&c.color].hsv[0];
        assert!(c.paint[0] >= f64::from(w.h[0]) && c.paint[0] <= f64::from(w.h[1]));
    }
}

#[test]
fn the_seed_decides_the_scene() {
    let config = config();
    let sim = sim(&config);
    assert_eq!(
        World::generate(&config, &sim, 6, 77).unwrap(),
        World::generate(&config, &sim, 6, 77).unwrap()
    );
    assert_ne!(
        World::generate(&config, &sim, 6, 77).unwrap(),
        World::generate(&config, &sim, 6, 78).unwrap()
    );
}

#[test]
fn an_impossible_scene_is_refused() {
    let config = config();
    let sim = sim(&config);
    let err = World::generate(&config, &sim, 60, 1).unwrap_err();
    assert!(err.placed < 60);
    assert!(err.to_string().contains("fewer cubes"));
}
