//! The visual servo in the sort engine, answered by a script: above the cube it looks, moves
//! the target by what the look measured and looks again until the cube is within
//! `sort.servo.tolerance_mm`, or descends after `sort.servo.max_iterations` looks; a look that
//! measures nothing descends as planned; an abort or a pause while it looks stops it there.

use crate::support::config;
use visarm::camera::Frame;
use visarm::config::Config;
use visarm::joint::ArmJointsDeg;
use visarm::servo::{BusCommand, BusEvent};
use visarm::sort::live::{LiveRun, RunCommand};
use visarm::sort::{
    Action, AlignExpectation, AlignMeasure, Engine, EngineState, GraspExpectation, GraspVerdict,
    LogKind, MotionStyle, Outcome, Perception, PickPlan, Planner, Purpose, Sighting, Survey,
};

const STEP_CAP: usize = 200;
const RED_XY: [f64; 2] = [250.0, 0.0];

fn red() -> Sighting {
    Sighting {
        color: "red".into(),
        top_mm: [RED_XY[0], RED_XY[1], 30.0],
        yaw_deg: 12.0,
        pixel: [640.0, 360.0],
        area_px: 4200.0,
    }
}

fn servo_config(max_iterations: u32) -> Config {
    let mut c = config();
    c.sort.visual_servo = true;
    c.sort.servo.max_iterations = max_iterations;
    c
}

fn measure(x: f64, y: f64) -> Outcome {
    Outcome::Aligned(AlignMeasure {
        shift_mm: [x, y, 0.0],
        jaws_seen: false,
        detail: "scripted".into(),
    })
}

struct Driver {
    engine: Engine,
    done: Vec<Action>,
    log: Vec<(LogKind, String)>,
}

impl Driver {
    fn new(config: &Config) -> Driver {
        Driver {
            engine: Engine::new(config, MotionStyle::Planned, None),
            done: Vec::new(),
            log: Vec::new(),
        }
    }

    fn feed(&mut self, outcome: Outcome) {
        let action = self.engine.next().cloned().expect("an action to answer");
        self.done.push(action);
        self.engine.feed(outcome);
        self.log
            .extend(self.engine.take_log().into_iter().map(|l| (l.kind, l.text)));
    }

    /// Moves and waits succeed up to the next question, which is returned unanswered.
    fn run_to_question(&mut self) -> Action {
        for _ in 0..STEP_CAP {
            let action = self.engine.next().cloned().expect("the run goes on");
            match action {
                Action::Move { .. } => self.feed(Outcome::Moved),
                Action::Wait { .. } => self.feed(Outcome::Waited),
                _ => return action,
            }
        }
        panic!("no question in {STEP_CAP} actions")
    }

    /// The survey shows the red cube; the engine's first look at it, unanswered.
    fn run_to_first_look(&mut self) -> Action {
        assert_eq!(self.run_to_question(), Action::Look);
        self.feed(Outcome::Looked(Survey {
            sightings: vec![red()],
            registration: "scripted".into(),
            maybe_hidden: Vec::new(),
        }));
        self.run_to_question()
    }

    /// The moves answered with this purpose, and their joints.
    fn joints(&self, pick: impl Fn(&Purpose) -> bool) -> Vec<ArmJointsDeg> {
        self.done
            .iter()
            .filter_map(|a| match a {
                Action::Move {
                    purpose,
                    joints_deg,
                    ..
                } if pick(purpose) => Some(*joints_deg),
                _ => None,
            })
            .collect()
    }

    fn lines(&self, kind: LogKind) -> Vec<&str> {
        self.log
            .iter()
            .filter(|(k, _)| *k == kind)
            .map(|(_, t)| t.as_str())
            .collect()
    }
}

fn is_above(p: &Purpose) -> bool {
    matches!(p, Purpose::AbovePick { .. })
}

fn is_descend(p: &Purpose) -> bool {
    matches!(p, Purpose::Descend { .. })
}

/// The planner's own pick of the red cube moved `shift` on the board, from `from`.
fn plan_shifted(config: &Config, shift: [f64; 2], from: &ArmJointsDeg) -> PickPlan {
    let mut s = red();
    s.top_mm[0] += shift[0];
    s.top_mm[1] += shift[1];
    Planner::from_config(config).pick(&s, from).unwrap()
}

fn same(a: &ArmJointsDeg, b: &ArmJointsDeg) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
}

#[test]
fn without_the_visual_servo_the_engine_never_looks_from_the_approach_point() {
    let mut d = Driver::new(&config());
    assert!(!config().sort.visual_servo, "shipped off");
    assert_eq!(d.run_to_question(), Action::Look);
    d.feed(Outcome::Looked(Survey {
        sightings: vec![red()],
        registration: "scripted".into(),
        maybe_hidden: Vec::new(),
    }));
    assert!(matches!(d.run_to_question(), Action::CheckGrasp { .. }));
    assert_eq!(d.engine.align_looks, 0);
}

#[test]
fn the_looks_move_the_target_until_the_cube_is_within_tolerance() {
    let config = servo_config(3);
    let mut d = Driver::new(&config);
    let Action::Align { look, expected, .. } = d.run_to_first_look() else {
        panic!("no look from the approach point")
    };
    assert_eq!(look, 1);
    assert_eq!(expected.color, "red");
    assert_eq!(expected.yaw_deg, 12.0);
    // The cube lies the approach distance ahead of the jaws, where the descent goes.
    let [x, y, z] = expected.cube_in_jaws_mm;
    let ahead = (x * x + y * y + z * z).sqrt();
    assert!(
        (ahead - config.pick.approach_mm).abs() < 5.0,
        "{:?}",
        expected.cube_in_jaws_mm
    );
    let first_above = d.joints(is_above)[0];
    d.feed(measure(6.0, -4.0));
    // Above the corrected target (planned from where the arm stands), and a second look.
    let Action::Align { look, .. } = d.run_to_question() else {
        panic!("no second look")
    };
    assert_eq!(look, 2);
    let aboves = d.joints(is_above);
    assert_eq!(aboves.len(), 2);
    let corrected = plan_shifted(&config, [6.0, -4.0], &first_above);
    assert!(same(&aboves[1], &corrected.above.joints_deg), "{aboves:?}");
    // Within the tolerance: straight down from here, on the corrected plan.
    d.feed(measure(0.8, 0.5));
    assert!(matches!(d.run_to_question(), Action::CheckGrasp { .. }));
    assert_eq!(d.joints(is_above).len(), 2, "no third trip above");
    assert!(same(&d.joints(is_descend)[0], &corrected.grasp.joints_deg));
    assert_eq!((d.engine.align_looks, d.engine.aligned_grasps), (2, 1));
    assert_eq!(d.engine.grasp_attempts, 1, "the looks are one grasp");
    let retry = d.lines(LogKind::Retry);
    assert!(
        retry.iter().any(|l| l.contains("look 1 of 3")
            && l.contains("(+6.0, -4.0) mm = 7.2 mm")
            && l.contains("looking again")),
        "{retry:?}"
    );
    let grasp_lines = d.lines(LogKind::Grasp);
    assert!(
        grasp_lines
            .iter()
            .any(|l| l.contains("look 2") && l.contains("within 2.0 mm across")),
        "{grasp_lines:?}"
    );
}

#[test]
fn a_cube_found_low_lowers_the_target_even_when_it_lies_square_below() {
    // Across within tolerance, 12 mm low: the height alone sends the arm above a lower target.
    let config = servo_config(3);
    let mut d = Driver::new(&config);
    d.run_to_first_look();
    let first_above = d.joints(is_above)[0];
    d.feed(Outcome::Aligned(AlignMeasure {
        shift_mm: [0.5, 0.0, -12.0],
        jaws_seen: false,
        detail: "scripted".into(),
    }));
    let Action::Align { look, .. } = d.run_to_question() else {
        panic!("no second look")
    };
    assert_eq!(look, 2);
    let mut low = red();
    low.top_mm[0] += 0.5;
    low.top_mm[2] -= 12.0;
    let corrected = Planner::from_config(&config)
        .pick(&low, &first_above)
        .unwrap();
    let aboves = d.joints(is_above);
    assert!(same(&aboves[1], &corrected.above.joints_deg), "{aboves:?}");
    let retry = d.lines(LogKind::Retry);
    assert!(
        retry.iter().any(
            |l| l.contains("-12.0 mm in height") && l.contains("(+0.5, +0.0, -12.0) mm in all")
        ),
        "{retry:?}"
    );
}

#[test]
fn after_the_last_look_the_jaws_descend_on_its_correction() {
    let config = servo_config(2);
    let mut d = Driver::new(&config);
    assert!(matches!(
        d.run_to_first_look(),
        Action::Align { look: 1, .. }
    ));
    d.feed(measure(5.0, 0.0));
    assert!(matches!(d.run_to_question(), Action::Align { look: 2, .. }));
    d.feed(measure(4.0, 0.0));
    // No third look: above the target corrected by both, then down.
    assert!(matches!(d.run_to_question(), Action::CheckGrasp { .. }));
    assert_eq!(d.engine.align_looks, 2);
    let aboves = d.joints(is_above);
    assert_eq!(aboves.len(), 3, "{aboves:?}");
    let last = plan_shifted(&config, [9.0, 0.0], &aboves[1]);
    assert!(same(&aboves[2], &last.above.joints_deg), "{aboves:?}");
    assert!(same(&d.joints(is_descend)[0], &last.grasp.joints_deg));
    let retry = d.lines(LogKind::Retry);
    assert!(
        retry
            .iter()
            .any(|l| l.contains("look 2 of 2") && l.contains("no more looks")),
        "{retry:?}"
    );
}

#[test]
fn a_look_that_measures_nothing_descends_as_planned() {
    let config = servo_config(3);
    let mut d = Driver::new(&config);
    assert!(matches!(d.run_to_first_look(), Action::Align { .. }));
    d.feed(Outcome::AlignFailed(visarm::sort::LookError::NotMeasured {
        reason: "no red blob near where the cube is expected".into(),
    }));
    assert!(matches!(d.run_to_question(), Action::CheckGrasp { .. }));
    let aboves = d.joints(is_above);
    assert_eq!(aboves.len(), 1);
    let planned = plan_shifted(&config, [0.0, 0.0], &config.poses.survey_deg);
    assert!(same(&aboves[0], &planned.above.joints_deg));
    assert!(same(&d.joints(is_descend)[0], &planned.grasp.joints_deg));
    let retry = d.lines(LogKind::Retry);
    assert!(
        retry
            .iter()
            .any(|l| l.contains("no red blob") && l.contains("descending as planned")),
        "{retry:?}"
    );
}

#[test]
fn a_correction_beyond_reach_descends_as_planned() {
    let config = servo_config(3);
    let mut d = Driver::new(&config);
    assert!(matches!(d.run_to_first_look(), Action::Align { .. }));
    d.feed(measure(400.0, 0.0));
    assert!(matches!(d.run_to_question(), Action::CheckGrasp { .. }));
    let planned = plan_shifted(&config, [0.0, 0.0], &config.poses.survey_deg);
    assert!(same(&d.joints(is_descend)[0], &planned.grasp.joints_deg));
    assert!(
        d.lines(LogKind::Retry)
            .iter()
            .any(|l| l.contains("not reachable")),
        "{:?}",
        d.log
    );
}

#[test]
fn abort_while_looking_from_the_approach_point_ends_the_run_there() {
    let config = servo_config(3);
    let mut d = Driver::new(&config);
    assert!(matches!(d.run_to_first_look(), Action::Align { .. }));
    d.engine.abort();
    assert_eq!(*d.engine.state(), EngineState::Aborted);
    assert!(d.engine.next().is_none());
    // A late answer changes nothing.
    d.engine.feed(measure(5.0, 0.0));
    assert!(d.engine.next().is_none());
}

/// Eyes that answer every visual-servo look with the same offset (and nothing else).
struct FixedOffset([f64; 3]);

impl Perception for FixedOffset {
    fn survey(&mut self, _: &Frame, _: &ArmJointsDeg) -> Result<Survey, visarm::sort::LookError> {
        Ok(Survey {
            sightings: vec![red()],
            registration: "scripted".into(),
            maybe_hidden: Vec::new(),
        })
    }
    fn grasp(
        &mut self,
        _: &Frame,
        _: &GraspExpectation,
    ) -> Result<GraspVerdict, visarm::sort::LookError> {
        Err(visarm::sort::LookError::Unsupported {
            what: "check a grasp",
        })
    }
    fn align(
        &mut self,
        _: &Frame,
        _: &AlignExpectation,
    ) -> Result<AlignMeasure, visarm::sort::LookError> {
        Ok(AlignMeasure {
            shift_mm: self.0,
            jaws_seen: false,
            detail: "fixed".into(),
        })
    }
}

fn blank(timestamp_ms: u64) -> Frame {
    Frame {
        width_px: 2,
        height_px: 2,
        bgr: vec![0; 12],
        seq: 0,
        timestamp_ms,
    }
}

/// Answers the live run's bus commands and frames until it waits for a visual-servo frame.
fn live_to_align(run: &mut LiveRun, mut commands: Vec<BusCommand>, now: &mut u64) {
    for _ in 0..STEP_CAP {
        if run.looking() && matches!(run.next_action(), Some(Action::Align { .. })) {
            return;
        }
        *now += 1000;
        commands = match commands.pop() {
            Some(BusCommand::Move { id, .. }) => run.on_bus_event(
                &BusEvent::MoveDone {
                    id,
                    pose: [90; visarm::servo::CHANNELS],
                },
                *now,
            ),
            Some(other) => panic!("{other:?}"),
            None if run.looking() => run.on_frame(&blank(*now), *now),
            None => run.tick(*now),
        };
    }
    panic!("the live run never looked from the approach point")
}

#[test]
fn a_pause_while_the_live_run_looks_from_the_approach_point_lets_the_look_finish() {
    let config = servo_config(3);
    let engine = Engine::new(&config, MotionStyle::Planned, None);
    let mut run = LiveRun::new(
        engine,
        Box::new(FixedOffset([5.0, 0.0, 0.0])),
        [0.0; 5],
        0.0,
    );
    let mut now = 0;
    let commands = run.command(RunCommand::Run, now);
    live_to_align(&mut run, commands, &mut now);
    // Space: pause. The look in flight takes its frame and is fed; nothing new is sent.
    assert!(run.command(RunCommand::Pause, now).is_empty());
    now += 10;
    let sent = run.on_frame(&blank(now), now);
    assert!(sent.is_empty(), "{sent:?}");
    assert!(!run.busy());
    assert_eq!(run.engine().align_looks, 1);
    // The next step goes above the corrected target.
    assert!(matches!(
        run.next_action(),
        Some(Action::Move {
            purpose: Purpose::AbovePick { .. },
            ..
        })
    ));
    let log: Vec<String> = run.take_log().into_iter().map(|l| l.text).collect();
    assert!(
        log.iter().any(|l| l.contains("visual servo look 1 of 3")),
        "{log:?}"
    );
}

/// One grasp of the red cube whose looks measure it `(6, -4)` mm and then `(0.8, 0.5)` mm off
/// the jaws (from the jaws the camera saw, or not), held: the place that follows, and the
/// engine's log.
fn place_after_looks(jaws_seen: bool) -> (Driver, Vec<ArmJointsDeg>) {
    let config = servo_config(3);
    let mut d = Driver::new(&config);
    d.run_to_first_look();
    for [x, y] in [[6.0, -4.0], [0.8, 0.5]] {
        d.feed(Outcome::Aligned(AlignMeasure {
            shift_mm: [x, y, 0.0],
            jaws_seen,
            detail: "scripted".into(),
        }));
        if !matches!(
            d.run_to_question(),
            Action::Align { .. } | Action::CheckGrasp { .. }
        ) {
            panic!("neither a look nor the check");
        }
    }
    d.feed(Outcome::Checked {
        verdict: GraspVerdict {
            held: true,
            detail: "scripted".into(),
            wrong_color: None,
            undecided: false,
        },
        board: None,
    });
    d.run_to_question();
    let bins = d.joints(|p| matches!(p, Purpose::AboveBin { .. } | Purpose::IntoBin { .. }));
    (d, bins)
}

#[test]
fn looks_that_saw_the_jaws_move_the_drop_into_the_bin_by_the_fitted_joint_errors() {
    // The arm stood 6 mm off in x and 4 mm in y of where the model put it: the fitted joint
    // errors move the bin's waypoints (which no look corrects); looks measured from the
    // mount alone teach nothing, and the drop is the model's.
    let config = servo_config(3);
    assert!(config.sort.servo.learn_joints, "shipped on");
    let (learned, moved) = place_after_looks(true);
    let (_, model) = place_after_looks(false);
    assert_eq!((moved.len(), model.len()), (2, 2), "{moved:?} {model:?}");
    let lift = learned.joints(|p| matches!(p, Purpose::Lift { .. }))[0];
    let plan = Planner::from_config(&config).place("red", &lift).unwrap();
    assert!(
        same(&model[0], &plan.above.joints_deg),
        "{model:?} vs {plan:?}"
    );
    let turned: f64 = moved[1]
        .iter()
        .zip(&model[1])
        .take(4)
        .map(|(a, b)| (a - b).abs())
        .sum();
    assert!(turned > 0.5, "the drop should move: {moved:?} vs {model:?}");
    let info = learned.lines(LogKind::Info);
    assert!(
        info.iter()
            .any(|l| l.contains("joint errors fitted to 2 look(s)")),
        "{info:?}"
    );
}
