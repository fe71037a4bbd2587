//! The visual servo's look on simulated frames with known truth: the true arm (biased joints,
//! a bent camera bracket) settled at the planned approach point above a cube, the frame
//! rendered there and measured. The truth is the cube's centre in the true jaw frame against
//! where the plan puts it, turned into the robot axes of the commanded jaws (what the look
//! reports): the jaw fingers found in the frame, and the offset across and in height, agree
//! with it where the mount's prediction alone does not.

use crate::support::*;
use nalgebra::{Point3, Translation3};
use visarm::config::Config;
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::paint::paint_for;
use visarm::sim::render::Renderer;
use visarm::sim::rng::SimRng;
use visarm::sim::world::World;
use visarm::sort::Sighting;
use visarm::sort::plan::Planner;
use visarm::vision::align::{AlignReading, Aligner, Target};

/// A rig: joint biases (base, shoulder, elbow, wrist pitch; deg) and the bracket's error
/// (translation mm, rotation rpy deg).
struct Rig {
    bias_deg: [f64; 4],
    mount_mm: [f64; 3],
    mount_deg: [f64; 3],
    /// `[sort.servo] jaw_search_px`: 0 takes the mount as it is.
    jaw_search_px: f64,
}

const TRUE_ARM: Rig = Rig {
    bias_deg: [0.0; 4],
    mount_mm: [0.0; 3],
    mount_deg: [0.0; 3],
    jaw_search_px: 0.0,
};

struct Look {
    reading: AlignReading,
    /// The cube's true offset from the planned place in the jaws, in the commanded jaws'
    /// robot axes, mm.
    truth_mm: [f64; 3],
}

fn rig_config(rig: &Rig) -> Config {
    let mut config = config();
    config.sort.servo.jaw_search_px = rig.jaw_search_px;
    let sim = config.sim.as_mut().unwrap();
    sim.arm.mount_error.translation_mm = rig.mount_mm;
    sim.arm.mount_error.rotation_rpy_deg = rig.mount_deg;
    let b = &mut sim.arm.bias_deg;
    [b.base, b.shoulder, b.elbow, b.wrist_pitch] = rig.bias_deg;
    config
}

/// The look above a blue cube at `xy` (yaw `yaw`), with a second blue cube at `other`, by a
/// new aligner.
fn look(rig: &Rig, xy: [f64; 2], yaw: f64, other: Option<[f64; 2]>, seed: u64) -> Look {
    let mut aligner = Aligner::new(&rig_config(rig)).unwrap();
    look_with(&mut aligner, rig, xy, yaw, other, seed)
}

/// The same by `aligner` (which keeps what earlier looks found of the bracket).
fn look_with(
    aligner: &mut Aligner,
    rig: &Rig,
    xy: [f64; 2],
    yaw: f64,
    other: Option<[f64; 2]>,
    seed: u64,
) -> Look {
    let config = rig_config(rig);
    let sim = sim(&config);
    let renderer = Renderer::new(&config).unwrap();
    let mut world = World::empty(&config, &sim);
    let mut rng = SimRng::new(seed);
    let paint = paint_for(&config.colors["blue"], sim.render.color_jitter, &mut rng);
    let cube = world.place_cube("blue", paint, xy[0], xy[1], yaw);
    if let Some(o) = other {
        world.place_cube("blue", paint, o[0], o[1], yaw);
    }
    let top = config.vision.cube_size_mm;
    let sighting = Sighting {
        color: "blue".into(),
        top_mm: [xy[0], xy[1], top],
        yaw_deg: yaw,
        pixel: [0.0, 0.0],
        area_px: 0.0,
    };
    let planner = Planner::from_config(&config);
    let plan = planner.pick(&sighting, &config.poses.survey_deg).unwrap();
    let open = config.gripper.open_deg;
    let servo = |q: &[f64; 5]| servo_command_deg(&config, q, open);
    let mut arm = ArmPhysics::new(
        ArmModel::from_config(&config, &sim),
        servo(&config.poses.survey_deg),
        seed,
    );
    let state = arm.settle(servo(&plan.above.joints_deg), false);
    let frame = renderer.render(&world, &state, &sim.render, seed);
    let in_jaws = planner.grasp_in_jaws(&plan);
    let others: Vec<[f64; 3]> = other
        .map(|o| vec![[o[0] - xy[0], o[1] - xy[1], 0.0]])
        .unwrap_or_default();
    let q = plan.above.joints_deg;
    let reading = aligner
        .measure(
            &frame.to_mat().unwrap(),
            &q,
            &Target {
                color: "blue",
                yaw_deg: yaw,
                in_jaws_mm: in_jaws,
                others_mm: &others,
            },
        )
        .unwrap();
    // Truth: the cube's centre in the true jaws, against the plan, in the commanded jaws'
    // robot axes.
    let pads = Translation3::new(0.0, 0.0, sim.gripper.pad_depth_mm);
    let true_jaws = state.tool_pose(&renderer.chain) * pads;
    let c = true_jaws.inverse() * (world.cubes[cube].pose * Point3::origin());
    let model_jaws = planner.arm().chain.frames(&q)[4] * pads;
    let d = model_jaws.rotation
        * nalgebra::Vector3::new(c.x - in_jaws[0], c.y - in_jaws[1], c.z - in_jaws[2]);
    Look {
        reading,
        truth_mm: [d.x, d.y, d.z],
    }
}

const PLACES: [([f64; 2], f64); 4] = [
    ([230.0, -40.0], 10.0),
    ([260.0, 30.0], -20.0),
    ([290.0, -10.0], 35.0),
    ([250.0, 70.0], 0.0),
];

fn errors(look: &Look) -> (f64, f64) {
    let s = look.reading.shift_mm.unwrap_or_else(|| {
        panic!(
            "nothing measured: {:?} (truth {:?})",
            look.reading, look.truth_mm
        )
    });
    let t = look.truth_mm;
    ((s[0] - t[0]).hypot(s[1] - t[1]), (s[2] - t[2]).abs())
}

fn check(l: &Look, max_across_mm: f64, max_height_mm: f64) -> (f64, f64) {
    let (across, height) = errors(l);
    assert!(
        across < max_across_mm && height < max_height_mm,
        "{across:.1} mm across, {height:.1} mm in height off the truth {:?}: {:?}",
        l.truth_mm,
        l.reading
    );
    (across, height)
}

#[test]
fn on_a_true_arm_the_look_finds_no_offset() {
    for (i, &(xy, yaw)) in PLACES.iter().enumerate() {
        let l = look(&TRUE_ARM, xy, yaw, None, 1 + i as u64);
        check(&l, 1.5, 4.5);
    }
}

#[test]
fn the_open_fingers_are_found_where_the_true_mount_puts_them() {
    let rig = Rig {
        jaw_search_px: 100.0,
        ..TRUE_ARM
    };
    let l = look(&rig, PLACES[2].0, PLACES[2].1, None, 42);
    let jaws = l.reading.jaws.clone().expect("the fingers are found");
    assert!(
        jaws.shift_px[0].hypot(jaws.shift_px[1]) <= 4.0 && jaws.inside_dark > 0.9,
        "{:?}",
        l.reading
    );
    check(&l, 1.5, 4.5);
}

#[test]
fn biased_shoulder_and_elbow_put_the_cube_low_and_the_look_measures_how_low() {
    let rig = Rig {
        bias_deg: [0.0, -3.0, 2.0, 0.0],
        ..TRUE_ARM
    };
    for (i, &(xy, yaw)) in PLACES.iter().enumerate() {
        let l = look(&rig, xy, yaw, None, 11 + i as u64);
        assert!(
            l.truth_mm[2] < -15.0,
            "the rig should put the cube low: {:?}",
            l.truth_mm
        );
        check(&l, 2.0, 4.0);
    }
}

#[test]
fn a_bent_bracket_is_seen_at_the_fingers_and_cancels() {
    // 3 deg of bracket turn the camera on the jaws: the cube appears some 60 px off where the
    // mount puts it, and the offset measured from the mount alone is 10-30 mm wrong. The
    // fingers show the turn; over a run's looks (their median) it cancels.
    let bent = Rig {
        bias_deg: [3.0, 2.0, -2.0, 3.0],
        mount_deg: [3.0, -3.0, 3.0],
        jaw_search_px: 100.0,
        ..TRUE_ARM
    };
    let blind = Rig {
        jaw_search_px: 0.0,
        ..bent
    };
    let mut aligner = Aligner::new(&rig_config(&bent)).unwrap();
    let mut worst_blind: f64 = 0.0;
    for (i, &(xy, yaw)) in PLACES.iter().enumerate() {
        let seed = 21 + i as u64;
        let l = look_with(&mut aligner, &bent, xy, yaw, None, seed);
        assert!(l.reading.turn_deg.is_some(), "{:?}", l.reading);
        check(&l, 5.0, 5.0);
        worst_blind = worst_blind.max(errors(&look(&blind, xy, yaw, None, seed)).0);
    }
    assert!(
        worst_blind > 8.0,
        "the bracket should mislead a look blind to the fingers"
    );
}

#[test]
fn a_second_cube_of_the_colour_nearer_the_prediction_is_not_taken_for_the_target() {
    // The arm is off by a base bias; another blue cube lies on the side the jaws miss to.
    let rig = Rig {
        bias_deg: [6.0, 0.0, 0.0, 0.0],
        ..TRUE_ARM
    };
    let l = look(&rig, [250.0, 0.0], 0.0, Some([250.0, 52.0]), 31);
    check(&l, 2.5, 5.0);
}

#[test]
fn fingers_turned_to_the_frames_bottom_edge_are_still_found_and_the_bracket_cancels() {
    // Rig E's bracket (5 mm and 3 deg on every axis) turns the camera so that the open
    // fingers sit at the frame's bottom edge, most of them out of view. The part in view is
    // where they are: one aligner's looks find them, and the cube's offset is measured from
    // them.
    let bent = Rig {
        bias_deg: [-4.0, 3.0, -3.0, 4.0],
        mount_mm: [5.0, -5.0, 5.0],
        mount_deg: [3.0, -3.0, 3.0],
        jaw_search_px: 160.0,
    };
    let mut aligner = Aligner::new(&rig_config(&bent)).unwrap();
    let mut measured = 0;
    for (i, &(xy, yaw)) in PLACES.iter().enumerate() {
        let l = look_with(&mut aligner, &bent, xy, yaw, None, 51 + i as u64);
        // Once a look found them, every look measures from them.
        if l.reading.turn_deg.is_some() {
            measured += 1;
            check(&l, 5.0, 8.0);
        }
    }
    assert!(
        measured >= 2,
        "only {measured} of 4 looks were measured from the fingers"
    );
}
