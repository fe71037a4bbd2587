//! The run report's grasp numbers come from the simulator's truth (the jaws' Grasped, Missed
//! and Released events), never from the engine's verdicts: eyes that always say "held" on an
//! arm whose picks all miss make the engine count first-try successes, the report none.

use crate::perfect_eyes::PerfectEyes;
use crate::support::config;
use visarm::camera::Frame;
use visarm::joint::ArmJointsDeg;
use visarm::report::{Audit, RunTimes};
use visarm::servo::{BusSettings, Gate, ServoBus};
use visarm::sim::backend::{SimOptions, SimRig};
use visarm::sort::run::{RunRig, run_to_end};
use visarm::sort::{
    Action, Engine, GraspExpectation, GraspVerdict, MotionStyle, Outcome, Perception, Purpose,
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

/// Sees the board as it is, and always says the jaws hold the cube.
struct HopefulEyes(PerfectEyes);

impl Perception for HopefulEyes {
    fn survey(
        &mut self,
        frame: &Frame,
        q: &ArmJointsDeg,
    ) -> Result<Survey, visarm::sort::LookError> {
        self.0.survey(frame, q)
    }
    fn grasp(
        &mut self,
        _: &Frame,
        _: &GraspExpectation,
    ) -> Result<GraspVerdict, visarm::sort::LookError> {
        Ok(GraspVerdict {
            held: true,
            detail: "hopeful".into(),
            wrong_color: None,
            undecided: false,
        })
    }
}

#[test]
fn a_false_held_is_no_first_try_success_but_a_false_positive() {
    let config = config();
    let sim = config.sim.as_ref().unwrap();
    let mut options = SimOptions::from_sim(sim);
    options.seed = 3;
    options.cube_count = 2;
    // A 15 degree base bias puts every pick tens of millimetres beside its cube.
    let mut bias = sim.arm.bias_deg;
    bias.base = 15.0;
    options.bias = Some(bias);
    let rig = SimRig::new(&config, &options).unwrap();
    let truth = rig.truth();
    let mut audit = Audit::new(&truth);
    let mut rig = Rig {
        bus: ServoBus::open(rig, BusSettings::from_config(&config)).unwrap(),
    };
    let gate = Gate::from_config(&config);
    let mut eyes = HopefulEyes(PerfectEyes {
        truth: truth.clone(),
        size_mm: config.vision.cube_size_mm,
    });
    let mut engine = Engine::new(&config, MotionStyle::Planned, None);
    let (mut checks, mut closings) = (0, 0);
    let cube_mm = config.vision.cube_size_mm;
    run_to_end(
        &mut engine,
        &mut rig,
        &gate,
        &mut eyes,
        150,
        &mut |action: &Action, outcome: &Outcome| {
            audit.on_step(action, outcome, &truth, cube_mm);
            match (action, outcome) {
                (Action::CheckGrasp { .. }, Outcome::Checked { .. }) => checks += 1,
                (
                    Action::Move {
                        purpose: Purpose::CloseJaws { .. },
                        ..
                    },
                    Outcome::Moved,
                ) => closings += 1,
                _ => {}
            }
        },
    );
    assert_eq!(truth.scene().world.score().correct, 0, "nothing was held");
    assert!(checks > 0 && closings > 0);
    assert!(
        engine.first_try_successes > 0,
        "the engine believed its eyes"
    );
    let times = RunTimes {
        sim_s: 1.0,
        firmware_limit_s: 1.0,
        wall_s: 1.0,
    };
    let r = audit.report(&engine, &truth, times, None);
    assert_eq!(r.first_try_successes, 0, "{r:#?}");
    assert_eq!(r.verify_false_positives, checks, "{r:#?}");
    assert_eq!(r.verify_false_negatives, 0, "{r:#?}");
    // Every closing is an attempt, charged to a true cube even when it closed on empty air.
    assert_eq!(r.grasp_attempts, closings, "{r:#?}");
    let charged: u32 = r.cubes.iter().map(|c| c.attempts).sum();
    assert_eq!(charged, closings, "{r:#?}");
    for c in &r.cubes {
        assert!(c.attempts > 0, "{r:#?}");
        assert!(
            c.reason.is_some(),
            "a cube left on the board has a reason: {r:#?}"
        );
    }
}
