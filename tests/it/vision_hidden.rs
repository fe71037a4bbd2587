//! A cube partly under the jaws' fingers in the camera's view (above a pick, where the fingers
//! reach into the view) is not detected, its blob having no cube's shape, and the frame's
//! report says a cube may be hidden there; a cube as near the camera clear of the fingers is
//! detected and nothing is said. On generated boards every such note stands beside a cube
//! that truly went undetected.

use crate::support::*;
use visarm::config::Config;
use visarm::sim::arm_model::TrueArmState;
use visarm::sim::paint::paint_for;
use visarm::sim::render::Renderer;
use visarm::sim::rng::SimRng;
use visarm::sim::world::World;
use visarm::sort::Sighting;
use visarm::sort::plan::Planner;
use visarm::vision::jaw_view::{JawView, Outline, bounds, contains};
use visarm::vision::{FrameReport, VisionPipeline};

/// A cube's colour and robot xy, mm.
type Placed = (&'static str, [f64; 2]);

/// The share of a cube's outline the fingers cover in the image at `q`, from a grid of samples.
fn covered(jaw: &JawView, q: &[f64; 5], cube: &Outline) -> f64 {
    let fingers = jaw.fingers(q);
    let (x0, y0, x1, y1) = bounds(cube);
    let (mut inside, mut under) = (0usize, 0usize);
    for i in 0..40 {
        for j in 0..40 {
            let p = [
                x0 + (x1 - x0) * (f64::from(i) + 0.5) / 40.0,
                y0 + (y1 - y0) * (f64::from(j) + 0.5) / 40.0,
            ];
            if contains(cube, p) {
                inside += 1;
                under += usize::from(fingers.iter().any(|f| contains(f, p)));
            }
        }
    }
    under as f64 / inside.max(1) as f64
}

/// The image point of a robot-frame point under the frame's registered board pose.
fn pixel(p: &VisionPipeline, robot: nalgebra::Point3<f64>) -> [f64; 2] {
    let pose = p.last_good().unwrap();
    p.intrinsics
        .project(&(pose * (p.board.to_robot.inverse() * robot)))
        .unwrap()
}

fn run(
    config: &Config,
    world: &World,
    state: &TrueArmState,
    q: &[f64; 5],
    seed: u64,
) -> (FrameReport, VisionPipeline) {
    let sim = sim(config);
    let frame = Renderer::new(config)
        .unwrap()
        .render(world, state, &sim.render, seed);
    let mut p = VisionPipeline::new(config).unwrap();
    let report = p.process(&frame, q).unwrap();
    (report, p)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn a_cube_under_the_fingers_is_noted_as_maybe_hidden_and_in_view_is_detected() {
    let config = config();
    let sim = sim(&config);
    let jaw = JawView::from_config(&config);
    let z = config.vision.cube_size_mm;
    // Above a pick at (250, 0): the fingers reach into the lower middle of the view.
    let aim = Sighting {
        color: "red".into(),
        top_mm: [250.0, 0.0, z],
        yaw_deg: 0.0,
        pixel: [0.0, 0.0],
        area_px: 0.0,
    };
    let q = Planner::from_config(&config)
        .pick(&aim, &config.poses.survey_deg)
        .unwrap()
        .above
        .joints_deg;
    let state = settled(&config, &sim, &q, 3);
    // A red cube under the left finger, then as near the camera clear of both; green and
    // blue in plain view.
    let scenes: [(bool, Vec<Placed>); 2] = [
        (
            true,
            vec![
                ("red", [235.0, 35.0]),
                ("green", [235.0, 130.0]),
                ("blue", [265.0, -60.0]),
            ],
        ),
        (
            false,
            vec![("red", [238.0, -45.0]), ("green", [238.0, 110.0])],
        ),
    ];
    for (hidden, cubes) in scenes {
        let mut world = World::empty(&config, &sim);
        let mut rng = SimRng::new(3);
        for &(color, [x, y]) in &cubes {
            let outline = jaw.board_cube(&q, [x, y, z], 0.0).unwrap();
            let under = covered(&jaw, &q, &outline);
            if color == "red" && hidden {
                assert!((0.1..0.5).contains(&under), "fingers over {under} of red");
            } else {
                assert_eq!(under, 0.0, "fingers over {color}");
            }
            let paint = paint_for(&config.colors[color], sim.render.color_jitter, &mut rng);
            world.place_cube(color, paint, x, y, 0.0);
        }
        let (report, p) = run(&config, &world, &state, &q, 3);
        assert!(report.workspace_found, "{report:?}");
        let json = serde_json::to_value(&report).unwrap();
        for &(color, [x, y]) in &cubes {
            let at = pixel(&p, nalgebra::Point3::new(x, y, z));
            let seen = report.detections.iter().find(|d| d.color == color);
            if color == "red" && hidden {
                assert!(seen.is_none(), "red under the finger detected: {seen:?}");
                let note = report.maybe_hidden.iter().find(|h| h.color == "red");
                let note = note.unwrap_or_else(|| panic!("no red note: {report:?}"));
                assert!(dist(note.pixel, at) < 50.0, "{note:?}, its top at {at:?}");
                assert!(note.to_string().contains("may be hidden"), "{note}");
                assert_eq!(report.maybe_hidden.len(), 1, "{:?}", report.maybe_hidden);
                assert_eq!(json["maybe_hidden"][0]["color"], "red", "{json}");
            } else {
                let seen = seen.unwrap_or_else(|| panic!("{color} in view missed: {report:?}"));
                assert!(dist(seen.pixel, at) < 3.0, "{seen:?} vs {at:?}");
            }
        }
        if !hidden {
            assert!(report.maybe_hidden.is_empty(), "{:?}", report.maybe_hidden);
            assert!(json.get("maybe_hidden").is_none(), "{json}");
        }
    }
}

#[test]
fn on_generated_boards_every_note_stands_beside_a_missed_cube() {
    let config = config();
    let sim = sim(&config);
    let q = config.poses.survey_deg;
    let (mut notes, mut plain) = (0, 0);
    for (seed, cubes) in [
        (11u64, 4usize),
        (12, 6),
        (13, 8),
        (14, 10),
        (15, 12),
        (16, 6),
    ] {
        let world = World::generate(&config, &sim, cubes, seed).unwrap();
        let state = settled(&config, &sim, &q, seed);
        let (report, p) = run(&config, &world, &state, &q, seed);
        if !report.workspace_found {
            continue;
        }
        let size = config.vision.cube_size_mm;
        let truth: Vec<(String, [f64; 2])> = world
            .cubes
            .iter()
            .map(|c| (c.color.clone(), pixel(&p, c.top_centre_mm(size))))
            .collect();
        for h in &report.maybe_hidden {
            let missed = truth.iter().any(|(color, at)| {
                *color == h.color
                    && dist(*at, h.pixel) < 60.0
                    && !report
                        .detections
                        .iter()
                        .any(|d| d.color == *color && dist(d.pixel, *at) < 10.0)
            });
            assert!(
                missed,
                "seed {seed}: {h} beside no missed cube; truth {truth:?}"
            );
            notes += 1;
        }
        plain += usize::from(report.maybe_hidden.is_empty() && report.detections.len() == cubes);
    }
    assert!(
        plain >= 3,
        "{plain} boards with every cube found and no note ({notes} notes)"
    );
}
