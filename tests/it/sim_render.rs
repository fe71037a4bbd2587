//! The camera renderer against OpenCV: corners, projection, distortion, determinism, light.

use crate::support::*;
use nalgebra::Point3;
use opencv::core::{Mat, Point2d, Point3d, Vector};
use opencv::prelude::*;
use visarm::sim::render::{RenderOptions, Renderer};
use visarm::sim::world::World;

fn camera_mat(m: [[f64; 3]; 3]) -> Mat {
    Mat::from_slice_2d(&m).unwrap()
}

fn dist_mat(d: [f64; 5]) -> Mat {
    Mat::from_slice(&d).unwrap().try_clone().unwrap()
}

#[test]
fn opencv_finds_the_rendered_board_where_the_model_projects_it() {
    let config = config();
    let (world, state, renderer, frame) = survey_frame(&config, 0, 11);
    let found = find_board(&frame, world.board.inner_corners_per_row())
        .expect("OpenCV finds the board at the survey pose");
    let cam = renderer.camera_pose(&state.joints_deg);
    let model: Vec<[f64; 2]> = world
        .board
        .inner_corners_robot()
        .iter()
        .map(|p| renderer.project(&cam, p).unwrap())
        .collect();
    assert_eq!(found.len(), model.len());
    let mut used = vec![false; model.len()];
    let mut worst: f64 = 0.0;
    for f in &found {
        let (i, d) = model
            .iter()
            .enumerate()
            .map(|(i, m)| (i, ((m[0] - f[0]).powi(2) + (m[1] - f[1]).powi(2)).sqrt()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(!used[i], "two detected corners matched model corner {i}");
        used[i] = true;
        worst = worst.max(d);
    }
    println!(
        "worst corner off by {worst:.3} px over {} corners",
        found.len()
    );
    assert!(worst < 0.5, "worst corner off by {worst:.3} px");
}

#[test]
fn model_projection_matches_opencv_project_points() {
    let config = config();
    let (world, state, renderer, _) = survey_frame(&config, 0, 1);
    let cam = renderer.camera_pose(&state.joints_deg);
    let robot_to_camera = cam.inverse();
    let mut points = Vector::<Point3d>::new();
    let mut ours = Vec::new();
    for p in world
        .board
        .inner_corners_robot()
        .iter()
        .chain(world.board.outer_corners_robot().iter())
    {
        let c = robot_to_camera * p;
        points.push(Point3d::new(c.x, c.y, c.z));
        ours.push(renderer.camera.project(&c).unwrap());
    }
    let zero = Mat::from_slice(&[0.0f64, 0.0, 0.0])
        .unwrap()
        .try_clone()
        .unwrap();
    let mut theirs = Vector::<Point2d>::new();
    opencv::calib3d::project_points_def(
        &points,
        &zero,
        &zero,
        &camera_mat(renderer.camera.matrix()),
        &dist_mat(renderer.camera.dist),
        &mut theirs,
    )
    .unwrap();
    for (o, t) in ours.iter().zip(theirs.iter()) {
        assert!(
            (o[0] - t.x).abs() < 1e-6 && (o[1] - t.y).abs() < 1e-6,
            "{o:?} vs {t:?}"
        );
    }
}

#[test]
fn distortion_round_trips_through_opencv_undistort_points() {
    let config = config();
    let renderer = Renderer::new(&config).unwrap();
    let cam = &renderer.camera;
    // Pixels across the whole image, corners included: our inverse against OpenCV's.
    let mut pixels = Vector::<Point2d>::new();
    let mut ours = Vec::new();
    for v in (0..=720).step_by(90) {
        for u in (0..=1280).step_by(160) {
            let (u, v) = (f64::from(u).min(1279.0), f64::from(v).min(719.0));
            pixels.push(Point2d::new(u, v));
            ours.push(cam.undistort_pixel(u, v));
        }
    }
    let mut theirs = Vector::<Point2d>::new();
    // OpenCV's plain undistortPoints stops after 5 iterations (about a pixel off in the corners
    // with this lens): iterate to convergence.
    let criteria = opencv::core::TermCriteria::new(
        opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
        200,
        1e-12,
    )
    .unwrap();
    opencv::calib3d::undistort_points_iter(
        &pixels,
        &mut theirs,
        &camera_mat(cam.matrix()),
        &dist_mat(cam.dist),
        &Mat::default(),
        &Mat::default(),
        criteria,
    )
    .unwrap();
    for ((x, y), t) in ours.iter().zip(theirs.iter()) {
        // Agree to well under a hundredth of a pixel.
        assert!(
            (x - t.x).abs() * cam.fx_px < 0.01 && (y - t.y).abs() * cam.fy_px < 0.01,
            "({x},{y}) vs {t:?}"
        );
    }
    // And forward: distorting OpenCV's undistorted points gives the pixels back.
    for (p, t) in pixels.iter().zip(theirs.iter()) {
        let [u, v] = cam.project(&Point3::new(t.x, t.y, 1.0)).unwrap();
        assert!(
            (u - p.x).abs() < 0.01 && (v - p.y).abs() < 0.01,
            "({u},{v}) vs {p:?}"
        );
    }
    // The lens really distorts: at a corner the undistorted ray differs by many pixels.
    let (x, _) = cam.undistort_pixel(0.0, 0.0);
    assert!(((cam.cx_px - 0.0) / cam.fx_px + x).abs() * cam.fx_px > 5.0);
}

#[test]
fn same_seed_gives_the_same_frame_and_scene_and_other_seeds_differ() {
    let config = config();
    let (w1, _, _, f1) = survey_frame(&config, 5, 42);
    let (w2, _, _, f2) = survey_frame(&config, 5, 42);
    assert_eq!(f1.bgr, f2.bgr, "same seed, same bytes");
    assert_eq!(w1, w2);
    let (w3, _, _, f3) = survey_frame(&config, 5, 43);
    assert_ne!(f1.bgr, f3.bgr);
    assert_ne!(w1.cubes[0].pose, w3.cubes[0].pose);
}

#[test]
fn noise_changes_with_the_frame_seed_only() {
    let config = config();
    let sim = sim(&config);
    let world = World::generate(&config, &sim, 3, 5).unwrap();
    let state = settled(&config, &sim, &config.poses.survey_deg, 5);
    let renderer = Renderer::new(&config).unwrap();
    let options = sim.render.clone();
    let a = renderer.render(&world, &state, &options, 1);
    let b = renderer.render(&world, &state, &options, 2);
    let differing = a.bgr.iter().zip(&b.bgr).filter(|(x, y)| x != y).count();
    assert!(
        differing > a.bgr.len() / 2,
        "noise should differ almost everywhere: {differing}"
    );
    let mean_diff = a
        .bgr
        .iter()
        .zip(&b.bgr)
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
        .sum::<f64>()
        / a.bgr.len() as f64;
    assert!(mean_diff < 6.0, "but only by noise: {mean_diff}");
    let quiet = RenderOptions {
        pixel_noise_sigma: 0.0,
        ..options.clone()
    };
    assert_eq!(
        renderer.render(&world, &state, &quiet, 1).bgr,
        renderer.render(&world, &state, &quiet, 2).bgr
    );
}

#[test]
fn light_level_scales_brightness_and_colour_temperature_tints() {
    let config = config();
    let sim = sim(&config);
    let world = World::generate(&config, &sim, 0, 5).unwrap();
    let state = settled(&config, &sim, &config.poses.survey_deg, 5);
    let renderer = Renderer::new(&config).unwrap();
    let base = RenderOptions {
        pixel_noise_sigma: 0.0,
        ..sim.render.clone()
    };
    let mean = |o: &RenderOptions, c: usize| {
        let f = renderer.render(&world, &state, o, 1);
        f.bgr
            .iter()
            .skip(c)
            .step_by(3)
            .map(|&v| f64::from(v))
            .sum::<f64>()
            / (f.bgr.len() / 3) as f64
    };
    let dim = RenderOptions {
        light_level: 0.5,
        ..base.clone()
    };
    let nominal = mean(&base, 1);
    assert!((mean(&dim, 1) / nominal - 0.5).abs() < 0.05);
    let warm = RenderOptions {
        color_temperature_k: 3000.0,
        ..base.clone()
    };
    let cool = RenderOptions {
        color_temperature_k: 9000.0,
        ..base
    };
    assert!(mean(&warm, 2) / mean(&warm, 0) > mean(&cool, 2) / mean(&cool, 0) + 0.3);
}

#[test]
fn distractors_add_a_skin_tone_blob() {
    let config = config();
    let sim = sim(&config);
    let world = World::generate(&config, &sim, 0, 5).unwrap();
    let state = settled(&config, &sim, &config.poses.survey_deg, 5);
    let renderer = Renderer::new(&config).unwrap();
    let plain = RenderOptions {
        distractors: false,
        ..sim.render.clone()
    };
    let busy = RenderOptions {
        distractors: true,
        ..plain.clone()
    };
    let skin = |frame: &visarm::camera::Frame| {
        let hsv = hsv(frame);
        let mut n = 0;
        for v in (0..720).step_by(4) {
            for u in (0..1280).step_by(4) {
                let [h, s, val] = hsv_at(&hsv, u, v);
                if (5..=16).contains(&h) && (80..=140).contains(&s) && val > 150 {
                    n += 1;
                }
            }
        }
        n
    };
    let f_plain = renderer.render(&world, &state, &plain, 9);
    let f_busy = renderer.render(&world, &state, &busy, 9);
    assert_eq!(skin(&f_plain), 0);
    assert!(skin(&f_busy) > 300, "{}", skin(&f_busy));
}

#[test]
fn cubes_show_lit_tops_and_darker_sides_of_their_colour() {
    let config = config();
    let (world, state, renderer, frame) = survey_frame(&config, 4, 8);
    let hsv = hsv(&frame);
    let cam = renderer.camera_pose(&state.joints_deg);
    for cube in &world.cubes {
        let top = cube.top_centre_mm(world.cube_size_mm);
        let [u, v] = renderer.project(&cam, &top).unwrap();
        let px = hsv_at(&hsv, u.round() as i32, v.round() as i32);
        assert!(
            in_class(&config, &cube.color, px),
            "{} top at ({u:.0},{v:.0}) is {px:?}",
            cube.color
        );
        // The side face turned most towards the camera, near its bottom, is darker than the top.
        let c = cube.pose.translation.vector;
        let to_camera = cam.translation.vector - c;
        let normal = [0usize, 1]
            .iter()
            .flat_map(|&a| {
                [1.0, -1.0].map(|s| cube.pose.rotation * (nalgebra::Vector3::ith(a, 1.0) * s))
            })
            .max_by(|a, b| a.dot(&to_camera).total_cmp(&b.dot(&to_camera)))
            .unwrap();
        let side = Point3::from(
            c + normal * (world.cube_size_mm / 2.0 + 0.01)
                - nalgebra::Vector3::z() * (world.cube_size_mm / 2.0 - 5.0),
        );
        let visible_side = renderer.project(&cam, &side).unwrap();
        let side_px = hsv_at(
            &hsv,
            visible_side[0].round() as i32,
            visible_side[1].round() as i32,
        );
        assert!(
            side_px[2] + 10 < px[2],
            "{}: side {side_px:?} vs top {px:?}",
            cube.color
        );
    }
}

#[test]
fn opencv_still_finds_the_board_in_dim_and_bright_light_and_with_distractors() {
    let config = config();
    let sim = sim(&config);
    let world = World::generate(&config, &sim, 0, 4).unwrap();
    let state = settled(&config, &sim, &config.poses.survey_deg, 4);
    let renderer = Renderer::new(&config).unwrap();
    for (light, distractors) in [(0.5, false), (1.6, false), (1.0, true)] {
        let options = RenderOptions {
            light_level: light,
            distractors,
            ..sim.render.clone()
        };
        let frame = renderer.render(&world, &state, &options, 4);
        assert!(
            find_board(&frame, world.board.inner_corners_per_row()).is_some(),
            "board not found at light {light}, distractors {distractors}"
        );
    }
}
