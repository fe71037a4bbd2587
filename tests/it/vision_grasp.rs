//! The grasp check at the lift pose, on simulated frames taken where the planner lifts the
//! jaws after closing them: a held cube is seen as held whatever the wrist roll, in dim and
//! bright light; empty jaws beside or above cubes of the target's colour are empty; a cube of
//! another colour in the jaws is a wrong catch, never the target.

use crate::support::*;
use visarm::config::Config;
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::paint::paint_for;
use visarm::sim::render::Renderer;
use visarm::sim::rng::SimRng;
use visarm::sim::world::World;
use visarm::sort::Sighting;
use visarm::sort::plan::Planner;
use visarm::vision::grasp::{BoardCube, Expected, GraspChecker, GraspReading};

/// A cube: colour, robot xy of its centre (mm), yaw (deg).
type Cube = (&'static str, [f64; 2], f64);

/// One check: the cube the engine aims at (where it believes it is), the cubes truly on the
/// board, where the last survey placed them (the aim among them), and the light.
struct Shot {
    aim: Cube,
    truth: Vec<Cube>,
    believed: Vec<Cube>,
    light: f64,
    seed: u64,
    /// The true arm's uncompensated assembly bias: base and shoulder, deg.
    bias_deg: [f64; 2],
}

/// What the check said, what the jaws truly hold, and the wrist roll of the check.
struct Seen {
    reading: GraspReading,
    truly_held: Option<String>,
    roll_deg: f64,
}

fn sighting(config: &Config, (color, [x, y], yaw): Cube) -> Sighting {
    Sighting {
        color: color.to_string(),
        top_mm: [x, y, config.vision.cube_size_mm],
        yaw_deg: yaw,
        pixel: [0.0, 0.0],
        area_px: 0.0,
    }
}

/// Plans the pick of `shot.aim` from the survey pose, runs the true arm through the grasp
/// (closing the jaws where it truly is) to the lift, renders the frame there and checks it.
fn shoot(shot: &Shot) -> Seen {
    let config = config();
    let sim = sim(&config);
    let renderer = Renderer::new(&config).unwrap();
    let mut world = World::empty(&config, &sim);
    let mut rng = SimRng::new(shot.seed);
    for &(color, [x, y], yaw) in &shot.truth {
        let paint = paint_for(&config.colors[color], sim.render.color_jitter, &mut rng);
        world.place_cube(color, paint, x, y, yaw);
    }
    let plan = Planner::from_config(&config)
        .pick(&sighting(&config, shot.aim), &config.poses.survey_deg)
        .unwrap();
    let servo = |q: &[f64; 5], g: f64| servo_command_deg(&config, q, g);
    let (open, closed) = (config.gripper.open_deg, config.gripper.closed_deg);
    let mut bias = sim.arm.bias_deg;
    (bias.base, bias.shoulder) = (shot.bias_deg[0], shot.bias_deg[1]);
    let mut arm = ArmPhysics::new(
        ArmModel::from_config(&config, &sim).with_bias(bias),
        servo(&config.poses.survey_deg, open),
        shot.seed,
    );
    let at_grasp = arm.settle(servo(&plan.grasp.joints_deg, open), false);
    world.close_gripper(&at_grasp.tool_pose(&renderer.chain));
    let holding = world.held().is_some();
    let at_lift = arm.settle(servo(&plan.lift.joints_deg, closed), holding);
    world.carry(&at_lift.tool_pose(&renderer.chain));
    let mut options = sim.render.clone();
    options.light_level = shot.light;
    let frame = renderer.render(&world, &at_lift, &options, shot.seed);
    // The last survey placed every cube where the engine believes it: the aim among them.
    let believed: Vec<BoardCube> = shot
        .believed
        .iter()
        .map(|&c| {
            let s = sighting(&config, c);
            BoardCube {
                top_mm: s.top_mm,
                yaw_deg: s.yaw_deg,
            }
        })
        .collect();
    let mut checker = GraspChecker::new(&config).unwrap();
    let reading = checker
        .check(
            &frame.to_mat().unwrap(),
            &Expected {
                color: shot.aim.0,
                joints_deg: plan.lift.joints_deg,
                board: &believed,
            },
        )
        .unwrap();
    Seen {
        reading,
        truly_held: world.held().map(|i| world.cubes[i].color.clone()),
        roll_deg: plan.lift.joints_deg[4],
    }
}

/// Places on the board with the aim's first: near and far rows, left and right, turned.
const PLACES: [([f64; 2], f64); 6] = [
    ([205.0, -60.0], 0.0),
    ([215.0, 90.0], 30.0),
    ([250.0, 0.0], -20.0),
    ([280.0, -45.0], 40.0),
    ([300.0, 60.0], 10.0),
    ([320.0, -10.0], -35.0),
];

const COLORS: [&str; 4] = ["red", "green", "blue", "yellow"];

fn shot(aim: Cube, truth: Vec<Cube>, believed: Vec<Cube>, light: f64, seed: u64) -> Seen {
    shoot(&Shot {
        aim,
        truth,
        believed,
        light,
        seed,
        bias_deg: [0.0, 0.0],
    })
}

#[test]
fn a_held_cube_is_seen_at_every_wrist_roll_in_dim_and_bright_light() {
    let mut rolls = Vec::new();
    for (i, &(xy, yaw)) in PLACES.iter().enumerate() {
        let cube = (COLORS[i % 4], xy, yaw);
        for light in [0.6, 1.0, 1.4] {
            let seen = shot(cube, vec![cube], vec![cube], light, 3 + i as u64);
            let r = &seen.reading;
            assert_eq!(seen.truly_held.as_deref(), Some(cube.0), "the jaws hold it");
            assert!(
                r.held,
                "{cube:?} at light {light}, roll {}: {r:?}",
                seen.roll_deg
            );
            assert_eq!(r.caught.as_deref(), Some(cube.0), "{r:?}");
            assert!(r.reason.is_none() && r.coverage >= 0.8, "{r:?}");
            rolls.push(seen.roll_deg);
        }
    }
    // The picks turn the wrist both ways, well away from the survey pose's roll.
    assert!(
        rolls.iter().any(|r| *r < -30.0) && rolls.iter().any(|r| *r > 30.0),
        "{rolls:?}"
    );
}

#[test]
fn empty_jaws_beside_or_above_a_cube_of_the_target_colour_are_empty() {
    for (i, &(xy, yaw)) in PLACES.iter().take(5).enumerate() {
        let cube = (COLORS[i % 4], xy, yaw);
        for light in [0.6, 1.4] {
            // The cube lies 20 mm beside where the engine believes it (a bias): the jaws
            // come up empty right above it.
            let aim = (cube.0, [xy[0], xy[1] + 20.0], yaw);
            let miss = shot(aim, vec![cube], vec![aim], light, 11 + i as u64);
            // Empty air where the engine believes a cube, a cube of its colour on the row
            // nearer the camera.
            let aim = (cube.0, [xy[0] + 40.0, xy[1]], yaw);
            let empty = shot(aim, vec![cube], vec![aim, cube], light, 11 + i as u64);
            for (what, seen) in [("beside", miss), ("near row", empty)] {
                let r = &seen.reading;
                assert_eq!(seen.truly_held, None, "{what}: the jaws are empty");
                assert!(
                    !r.held && r.caught.is_none(),
                    "{what} {cube:?} {light}: {r:?}"
                );
                assert!(r.reason.is_some() && r.coverage < 0.5, "{what}: {r:?}");
            }
        }
    }
}

#[test]
fn a_cube_of_another_colour_in_the_jaws_is_a_wrong_catch() {
    for (i, &(xy, yaw)) in PLACES.iter().take(4).enumerate() {
        // The engine believes a yellow cube where a green one lies (and the jaws take it).
        let (aimed, there) = if i % 2 == 0 {
            ("yellow", "green")
        } else {
            ("blue", "red")
        };
        let aim = (aimed, xy, yaw);
        let seen = shot(aim, vec![(there, xy, yaw)], vec![aim], 1.0, 21 + i as u64);
        let r = &seen.reading;
        assert_eq!(seen.truly_held.as_deref(), Some(there));
        assert!(!r.held, "never the target: {r:?}");
        assert_eq!(r.caught.as_deref(), Some(there), "{r:?}");
        assert!(r.reason.as_deref().unwrap_or("").contains(there), "{r:?}");
    }
}

#[test]
fn a_held_cube_beside_a_board_cube_of_its_colour_is_still_held() {
    for (i, &(xy, yaw)) in PLACES.iter().take(4).enumerate() {
        let color = COLORS[i % 4];
        let cube = (color, xy, yaw);
        // Its neighbour of the same colour 40 mm nearer the camera and 40 mm across: in the
        // image it touches the held cube's outline.
        let near = (color, [xy[0] - 40.0, xy[1] + 40.0], 0.0);
        let seen = shot(cube, vec![cube, near], vec![cube, near], 1.0, 31 + i as u64);
        let r = &seen.reading;
        assert_eq!(seen.truly_held.as_deref(), Some(color));
        assert!(r.held, "{cube:?}: {r:?}");
        assert!(r.kept_out >= 1, "the board's cubes are kept out: {r:?}");
    }
}

#[test]
fn empty_jaws_over_a_crowded_board_of_a_biased_arm_are_empty() {
    // An uncompensated bias turns the arm away from where FK puts it: the jaws close beside
    // the cube aimed at, and the board's cubes appear where FK does not expect them.
    let board = vec![
        ("blue", [250.0, -20.0], 10.0),
        ("yellow", [285.0, -25.0], 0.0),
        ("green", [250.0, 20.0], -15.0),
        ("blue", [215.0, -15.0], 30.0),
        ("red", [250.0, -60.0], 0.0),
    ];
    let mut empty = 0;
    for (i, &aim) in board.iter().enumerate() {
        for bias_deg in [[3.0, -2.0], [-3.0, 2.0]] {
            let seen = shoot(&Shot {
                aim,
                truth: board.clone(),
                believed: board.clone(),
                light: 1.0,
                seed: 41 + i as u64,
                bias_deg,
            });
            let r = &seen.reading;
            // Never a cube the jaws do not hold, whatever they hold.
            match &seen.truly_held {
                None => {
                    empty += 1;
                    assert!(!r.held && r.caught.is_none(), "{aim:?} {bias_deg:?}: {r:?}");
                }
                Some(c) => assert_eq!(r.caught.as_ref(), Some(c), "{aim:?} {bias_deg:?}: {r:?}"),
            }
        }
    }
    assert!(empty >= 5, "the bias empties most closings: {empty} of 10");
}
