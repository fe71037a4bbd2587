//! A cube of one colour taken for another: the jaws catch a cube whose colour is not the one
//! the engine aimed at. The run report counts the wrong catch from the simulator's truth, and a
//! grasp check that calls it "held" is a false positive whose cube lands in the wrong bin; a
//! check that names the true colour sends it to its own bin, and nothing is misplaced.

use crate::perfect_eyes::PerfectEyes;
use crate::support::config;
use visarm::camera::Frame;
use visarm::joint::ArmJointsDeg;
use visarm::report::{Audit, RunReport, RunTimes};
use visarm::servo::{BusSettings, Gate, ServoBus};
use visarm::sim::backend::{SimOptions, SimRig};
use visarm::sort::run::{RunRig, run_to_end};
use visarm::sort::{
    Action, Engine, EngineState, GraspExpectation, GraspVerdict, MotionStyle, Outcome, Perception,
    Survey,
};

struct Rig {
    bus: ServoBus<SimRig>,
}

impl RunRig for Rig {
    type Link = SimRig;
    fn bus(&mut self) -> &mut ServoBus<SimRig> {
        &mut self.bus
    }
    fn wait_ms(&mut self, ms: u64) {
        let t = self.bus.transport_mut();
        let now = visarm::servo::Transport::now_ms(t);
        t.idle_until(now + ms);
    }
    fn frame(&mut self) -> Result<Frame, visarm::sort::FrameError> {
        Ok(Frame {
            width_px: 1,
            height_px: 1,
            bgr: vec![0; 3],
            seq: 0,
            timestamp_ms: 0,
        })
    }
}

/// Sees the board as it is but takes the cube at `position` for a `believed` one; the grasp
/// check either names the colour truly in the jaws or always says "held".
struct MislabelEyes {
    inner: PerfectEyes,
    position: [f64; 2],
    believed: String,
    hopeful: bool,
}

impl Perception for MislabelEyes {
    fn survey(
        &mut self,
        frame: &Frame,
        q: &ArmJointsDeg,
    ) -> Result<Survey, visarm::sort::LookError> {
        let mut survey = self.inner.survey(frame, q)?;
        for s in &mut survey.sightings {
            if (s.top_mm[0] - self.position[0]).hypot(s.top_mm[1] - self.position[1]) < 1.0 {
                s.color = self.believed.clone();
            }
        }
        Ok(survey)
    }
    fn grasp(
        &mut self,
        frame: &Frame,
        expected: &GraspExpectation,
    ) -> Result<GraspVerdict, visarm::sort::LookError> {
        if self.hopeful {
            return Ok(GraspVerdict {
                held: true,
                detail: "hopeful".into(),
                wrong_color: None,
                undecided: false,
            });
        }
        self.inner.grasp(frame, expected)
    }
}

/// Sorts two cubes with the first taken for another colour; the report, and the true colour
/// of the cube mislabelled.
fn sort_mislabelled(hopeful: bool) -> (RunReport, String, Engine) {
    let config = config();
    let mut options = SimOptions::from_sim(config.sim.as_ref().unwrap());
    options.seed = 3;
    options.cube_count = 2;
    let rig = SimRig::new(&config, &options).unwrap();
    let truth = rig.truth();
    let scene = truth.scene();
    let first = &scene.world.cubes[0];
    let true_color = first.color.clone();
    let other = &scene.world.cubes[1].color;
    let believed = ["red", "green", "blue", "yellow"]
        .into_iter()
        .find(|c| *c != true_color && c != other)
        .unwrap()
        .to_string();
    let t = first.pose.translation.vector;
    let mut audit = Audit::new(&truth);
    let mut rig = Rig {
        bus: ServoBus::open(rig, BusSettings::from_config(&config)).unwrap(),
    };
    let gate = Gate::from_config(&config);
    let mut eyes = MislabelEyes {
        inner: PerfectEyes {
            truth: truth.clone(),
            size_mm: config.vision.cube_size_mm,
        },
        position: [t.x, t.y],
        believed,
        hopeful,
    };
    let mut engine = Engine::new(&config, MotionStyle::Planned, None);
    let cube_mm = config.vision.cube_size_mm;
    run_to_end(
        &mut engine,
        &mut rig,
        &gate,
        &mut eyes,
        300,
        &mut |action: &Action, outcome: &Outcome| audit.on_step(action, outcome, &truth, cube_mm),
    );
    let times = RunTimes {
        sim_s: 1.0,
        firmware_limit_s: 1.0,
        wall_s: 1.0,
    };
    let report = audit.report(&engine, &truth, times, None);
    (report, true_color, engine)
}

#[test]
fn a_wrong_catch_called_held_is_a_false_positive_and_a_cube_in_the_wrong_bin() {
    let (r, _, engine) = sort_mislabelled(true);
    assert_eq!(
        *engine.state(),
        EngineState::Finished,
        "{:?}",
        engine.faults
    );
    assert_eq!(r.wrong_color_catches, 1, "{r:#?}");
    assert_eq!(r.verify_false_positives, 1, "{r:#?}");
    assert_eq!(r.cubes_misplaced, 1, "{r:#?}");
    assert_eq!(r.cubes_sorted_correctly, 1, "{r:#?}");
    assert_eq!(r.cubes[0].result, "misplaced", "{r:#?}");
}

#[test]
fn a_wrong_catch_named_by_the_check_goes_to_its_own_bin() {
    let (r, true_color, engine) = sort_mislabelled(false);
    assert_eq!(
        *engine.state(),
        EngineState::Finished,
        "{:?}",
        engine.faults
    );
    assert_eq!(
        r.wrong_color_catches, 1,
        "the truth still counts the catch: {r:#?}"
    );
    assert_eq!(
        (r.verify_false_positives, r.verify_false_negatives),
        (0, 0),
        "{r:#?}"
    );
    assert_eq!(
        (r.cubes_misplaced, r.cubes_sorted_correctly),
        (0, 2),
        "{r:#?}"
    );
    assert_eq!(r.cubes[0].color, true_color);
    assert_eq!(r.cubes[0].result, "sorted", "{r:#?}");
}
