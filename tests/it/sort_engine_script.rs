//! The sort engine on its own, answered by a script instead of a rig: every move and wait
//! succeeds unless a test says otherwise, and each question the engine asks (a look, a grasp
//! check) takes the script's next answer. Surveys and verdicts are built by hand from the
//! engine's public types, with cubes where the board lies in the shipped config (robot x from
//! about 190 to 328 mm, y from about -85 to 145 mm, tops 30 mm up).

use crate::perfect_eyes::PerfectEyes;
use crate::support::config;
use visarm::camera::{CameraError, Frame};
use visarm::config::Config;
use visarm::joint::ArmJointsDeg;
use visarm::servo::{BusError, BusSettings, Gate, ResetEvidence, ServoBus};
use visarm::sim::backend::{SimOptions, SimRig};
use visarm::sort::run::{RunRig, execute};
use visarm::sort::{
    Action, ActionError, CubeRecord, CubeStatus, Engine, EngineState, Fault, FrameError,
    GraspVerdict, LogKind, LogLine, LookError, MotionStyle, Outcome, Purpose, Sighting, Survey,
};

/// Far more moves and waits than one pick-and-place needs: a run that never asks a question
/// within this many is stuck.
const STEP_CAP: usize = 200;

// Cubes on the board, robot frame (top-face centres).
const RED_XY: [f64; 2] = [250.0, 0.0];
const BLUE_XY: [f64; 2] = [220.0, 60.0];
const GREEN_XY: [f64; 2] = [280.0, -40.0];
/// Beyond the arm's reach (shoulder to grasp point is under 400 mm), off the board.
const FAR_XY: [f64; 2] = [520.0, 0.0];

fn cube(color: &str, [x, y]: [f64; 2]) -> Sighting {
    Sighting {
        color: color.to_string(),
        top_mm: [x, y, 30.0],
        yaw_deg: 12.0,
        pixel: [640.0, 360.0],
        area_px: 4200.0,
    }
}

/// A survey that found no board, for this reason.
fn no_board(why: &str) -> LookError {
    LookError::BoardNotFound { reason: why.into() }
}

/// The bus error of a controller that reset.
fn reset() -> BusError {
    BusError::Reset(ResetEvidence::ReadyWhileIdle)
}

fn survey(sightings: Vec<Sighting>) -> Survey {
    Survey {
        sightings,
        registration: "45 corners, 0.31 px".to_string(),
        maybe_hidden: Vec::new(),
    }
}

/// What the script answers to the engine's next question.
#[derive(Debug)]
enum Answer {
    /// The survey shows these cubes.
    See(Vec<Sighting>),
    /// A survey that also saw blobs with no cube's shape (the vision's maybe-hidden lines).
    SeeHidden(Vec<Sighting>, Vec<&'static str>),
    /// The survey fails with this reason.
    Blind(&'static str),
    /// The grasp check's verdict and what the same frame shows of the board (`None`: the
    /// board could not be read in it).
    Grasp {
        held: bool,
        board: Option<Vec<Sighting>>,
    },
    /// The check sees a cube of this colour between the jaws instead of the one aimed at.
    Caught(&'static str),
    /// The check's view cannot tell (the board's cubes behind the jaws).
    Undecided,
}

use Answer::{Blind, Caught, Grasp, See, SeeHidden, Undecided};

fn held() -> Answer {
    Grasp {
        held: true,
        board: None,
    }
}

/// Not held, and the check frame shows `board`.
fn missed(board: Vec<Sighting>) -> Answer {
    Grasp {
        held: false,
        board: Some(board),
    }
}

/// The scripted-outcome driver: the engine, and every action it was answered in order.
struct Driver {
    engine: Engine,
    config: Config,
    done: Vec<Action>,
}

impl Driver {
    fn new(config: Config, style: MotionStyle, max_attempts: Option<u32>) -> Driver {
        let engine = Engine::new(&config, style, max_attempts);
        Driver {
            engine,
            config,
            done: Vec::new(),
        }
    }

    fn planned(config: Config) -> Driver {
        Driver::new(config, MotionStyle::Planned, None)
    }

    fn state(&self) -> &EngineState {
        self.engine.state()
    }

    fn record(&self, id: usize) -> &CubeRecord {
        self.engine
            .cubes()
            .get(id)
            .unwrap_or_else(|| panic!("no cube #{id}: {:#?}", self.engine.cubes().all()))
    }

    /// Feeds `outcome` to the engine's next action (which must exist).
    fn feed(&mut self, outcome: Outcome) {
        let action = self
            .engine
            .next()
            .cloned()
            .unwrap_or_else(|| panic!("nothing to answer; state {:?}", self.state()));
        self.done.push(action);
        self.engine.feed(outcome);
    }

    /// Answers every move and wait with success until the engine asks something else (a
    /// look, a grasp check, finish); that action, or `None` when the engine stopped.
    fn answer_until_question(&mut self) -> Option<Action> {
        for _ in 0..STEP_CAP {
            let action = self.engine.next()?.clone();
            match action {
                Action::Move { .. } => self.feed(Outcome::Moved),
                Action::Wait { .. } => self.feed(Outcome::Waited),
                _ => return Some(action),
            }
        }
        panic!(
            "{STEP_CAP} moves and waits without a question; last {:?}",
            self.done.last()
        )
    }

    /// Answers moves and waits until the next action is a move for which `pick` holds; that
    /// move, not yet answered.
    fn answer_until_move(&mut self, pick: impl Fn(&Purpose) -> bool) -> Action {
        for _ in 0..STEP_CAP {
            let action = self
                .engine
                .next()
                .cloned()
                .unwrap_or_else(|| panic!("the run stopped: {:?}", self.state()));
            match &action {
                Action::Move { purpose, .. } if pick(purpose) => return action,
                Action::Move { .. } => self.feed(Outcome::Moved),
                Action::Wait { .. } => self.feed(Outcome::Waited),
                other => panic!("'{other}' came before the move looked for"),
            }
        }
        panic!("{STEP_CAP} actions without the move looked for")
    }

    /// Answers the engine's questions in order with `answers` (moves and waits succeed).
    fn play(&mut self, answers: impl IntoIterator<Item = Answer>) {
        for answer in answers {
            let question = self.answer_until_question().unwrap_or_else(|| {
                panic!("the run stopped ({:?}) with {answer:?} left", self.state())
            });
            let outcome = match (&question, answer) {
                (Action::Look, See(sightings)) => Outcome::Looked(survey(sightings)),
                (Action::Look, SeeHidden(sightings, hidden)) => Outcome::Looked(Survey {
                    maybe_hidden: hidden.iter().map(|h| h.to_string()).collect(),
                    ..survey(sightings)
                }),
                (Action::Look, Blind(why)) => Outcome::LookFailed(no_board(why)),
                (Action::CheckGrasp { .. }, Grasp { held, board }) => Outcome::Checked {
                    verdict: GraspVerdict {
                        held,
                        detail: if held {
                            "area 4210 px, aspect 0.9, centred".to_string()
                        } else {
                            "largest blob 120 px".to_string()
                        },
                        wrong_color: None,
                        undecided: false,
                    },
                    board: board.map(survey),
                },
                (Action::CheckGrasp { .. }, Caught(color)) => Outcome::Checked {
                    verdict: GraspVerdict {
                        held: false,
                        detail: format!("{color} fills 96 % of 9000 px"),
                        wrong_color: Some(color.to_string()),
                        undecided: false,
                    },
                    board: None,
                },
                (Action::CheckGrasp { .. }, Undecided) => Outcome::Checked {
                    verdict: GraspVerdict {
                        held: false,
                        detail: "the board's cubes lie behind all of it".to_string(),
                        wrong_color: None,
                        undecided: true,
                    },
                    board: None,
                },
                (q, a) => panic!("script out of step: {a:?} for '{q}'"),
            };
            self.feed(outcome);
        }
    }

    /// Runs on to the engine's `Finish` and answers it.
    fn finish(&mut self) {
        match self.answer_until_question() {
            Some(Action::Finish) => self.feed(Outcome::Waited),
            other => panic!("expected finish, got {other:?} in {:?}", self.state()),
        }
        assert_eq!(*self.state(), EngineState::Finished);
    }

    /// How many moves of the kind `pick` were answered for cube `id`.
    fn moves(&self, id: usize, pick: impl Fn(&Purpose) -> Option<usize>) -> usize {
        self.done
            .iter()
            .filter(|a| match a {
                Action::Move { purpose, .. } => pick(purpose) == Some(id),
                _ => false,
            })
            .count()
    }

    fn closings(&self, id: usize) -> usize {
        self.moves(id, |p| match p {
            Purpose::CloseJaws { cube } => Some(cube.id),
            _ => None,
        })
    }

    fn drops(&self, id: usize) -> usize {
        self.moves(id, |p| match p {
            Purpose::OpenJaws { cube } => Some(cube.id),
            _ => None,
        })
    }
}

fn lines(log: &[LogLine], kind: LogKind) -> Vec<&str> {
    log.iter()
        .filter(|l| l.kind == kind)
        .map(|l| l.text.as_str())
        .collect()
}

fn with_max_attempts(n: u32) -> Config {
    let mut c = config();
    c.sort.max_attempts = n;
    c
}

/// A cube given up on says why; one that was not has no reason; a grasp failure counts the
/// grasps really tried (never fewer than one).
fn assert_reasons_honest(engine: &Engine) {
    for r in engine.cubes().all() {
        let reason = r.gave_up_reason();
        match &r.status {
            CubeStatus::Skipped(why) => {
                assert!(!why.trim().is_empty(), "#{} skipped without a reason", r.id);
                assert_eq!(reason.as_deref(), Some(why.as_str()), "#{}", r.id);
            }
            CubeStatus::Failed => {
                assert!(r.attempts >= 1, "#{} failed without a grasp: {r:?}", r.id);
                let why = reason.unwrap_or_default();
                assert!(
                    why.contains(&format!("after {} attempt", r.attempts)),
                    "#{} reason {why:?} does not count its {} attempt(s)",
                    r.id,
                    r.attempts
                );
            }
            _ => assert_eq!(reason, None, "#{} was not given up: {r:?}", r.id),
        }
        if r.attempts == 0 {
            assert!(
                !r.gave_up_reason().unwrap_or_default().contains("not held"),
                "#{} never grasped but reported not held: {r:?}",
                r.id
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Looks
// ---------------------------------------------------------------------------------------------

#[test]
fn the_run_starts_by_surveying_with_open_jaws() {
    let mut d = Driver::planned(config());
    let open = d.config.gripper.open_deg;
    let settle = d.config.pick.settle_ms;
    let survey_deg = d.config.poses.survey_deg;
    match d.engine.next() {
        Some(Action::Move {
            joints_deg,
            gripper_deg,
            purpose: Purpose::Survey,
            ..
        }) => {
            assert_eq!(*joints_deg, survey_deg);
            assert_eq!(*gripper_deg, open);
        }
        other => panic!("first action {other:?}"),
    }
    d.feed(Outcome::Moved);
    assert_eq!(d.engine.next(), Some(&Action::Wait { ms: settle }));
    d.feed(Outcome::Waited);
    assert_eq!(d.engine.next(), Some(&Action::Look));
}

#[test]
fn three_failed_looks_in_a_row_fault_the_run() {
    let mut d = Driver::planned(config());
    let settle = d.config.pick.settle_ms;
    d.play([Blind("no frame"), Blind("board not found")]);
    assert_eq!(*d.state(), EngineState::Running);
    // Each failure settles again and looks again, without moving.
    assert_eq!(d.engine.next(), Some(&Action::Wait { ms: settle }));
    let retries = d.engine.take_log();
    assert_eq!(lines(&retries, LogKind::Retry).len(), 2, "{retries:?}");
    assert!(d.engine.faults.is_empty());

    d.play([Blind("board not found: 3 corners")]);
    let EngineState::Faulted(fault) = d.state().clone() else {
        panic!("third failed look: {:?}", d.state());
    };
    // The fault counts the looks and keeps the last one's reason as data.
    let Fault::Blind {
        looks: 3,
        last: LookError::BoardNotFound { reason },
    } = &fault
    else {
        panic!("{fault:?}");
    };
    assert_eq!(reason, "board not found: 3 corners");
    let why = fault.to_string();
    assert!(why.contains('3'), "{why}");
    assert!(why.contains("board not found: 3 corners"), "{why}");
    assert_eq!(d.engine.faults, vec![fault.clone()]);
    assert_eq!(d.engine.next(), None, "nothing planned while faulted");
    let log = d.engine.take_log();
    assert_eq!(lines(&log, LogKind::Fault), vec![why.as_str()]);
    // Only one survey move: the retries looked from where the arm stood.
    let survey_moves = d
        .done
        .iter()
        .filter(|a| matches!(a, Action::Move { .. }))
        .count();
    assert_eq!(survey_moves, 1, "{:?}", d.done);
    // A late answer changes nothing.
    d.engine
        .feed(Outcome::Looked(survey(vec![cube("red", RED_XY)])));
    assert!(matches!(d.state(), EngineState::Faulted(_)));
    assert!(d.engine.cubes().all().is_empty());
}

#[test]
fn a_good_look_resets_the_failed_look_count() {
    let mut d = Driver::planned(config());
    d.play([Blind("no frame"), Blind("no frame")]);
    d.play([See(vec![cube("red", RED_XY)]), held()]);
    // The next survey after the drop may fail twice more without a fault.
    d.play([Blind("no frame"), Blind("no frame")]);
    assert_eq!(*d.state(), EngineState::Running, "{:?}", d.engine.faults);
    d.play([See(vec![])]);
    d.finish();
    assert_eq!(d.record(1).status, CubeStatus::Placed);
    assert!(d.engine.faults.is_empty());
}

#[test]
fn a_survey_that_saw_a_cut_blob_says_a_cube_may_be_hidden_and_plans_nothing_from_it() {
    let mut d = Driver::planned(config());
    let note = "a red blob of 2100 px at (640, 300) has no cube's shape: a cube may be hidden";
    d.play([SeeHidden(vec![], vec![note])]);
    let log = d.engine.take_log();
    let info = lines(&log, LogKind::Info);
    assert!(
        info.contains(&format!("survey: {note}").as_str()),
        "{info:?}"
    );
    // Nothing is picked from it: the board is empty.
    d.finish();
    assert_eq!(d.engine.grasp_attempts, 0);
    // A plain survey says nothing of the kind.
    let mut plain = Driver::planned(config());
    plain.play([See(vec![])]);
    let log = plain.engine.take_log();
    assert!(
        !log.iter().any(|l| l.text.contains("may be hidden")),
        "{log:?}"
    );
}

#[test]
fn an_empty_board_finishes_the_run() {
    let mut d = Driver::planned(config());
    d.play([See(vec![])]);
    d.finish();
    assert!(d.engine.cubes().all().is_empty());
    assert_eq!(d.engine.grasp_attempts, 0);
    assert_eq!(d.engine.next(), None);
}

// ---------------------------------------------------------------------------------------------
// Grasps and retries
// ---------------------------------------------------------------------------------------------

#[test]
fn a_cube_held_first_time_is_carried_to_its_bin() {
    let mut d = Driver::planned(config());
    let hold = d.config.gripper.hold_deg;
    let open = d.config.gripper.open_deg;
    let bin = d.config.bins["red"];
    d.play([See(vec![cube("red", RED_XY)]), held()]);
    assert_eq!(d.record(1).status, CubeStatus::Verified);
    let drop = d.answer_until_move(|p| matches!(p, Purpose::OpenJaws { .. }));
    let Action::Move {
        tool_mm,
        gripper_deg,
        ..
    } = &drop
    else {
        panic!("not a move: {drop:?}")
    };
    assert_eq!(*gripper_deg, open);
    assert!(
        (tool_mm[0] - bin[0]).hypot(tool_mm[1] - bin[1]) < 1.0,
        "dropped at {tool_mm:?}, bin {bin:?}"
    );
    // Carried with the jaws relaxed to the hold angle.
    let carried: Vec<f64> = d
        .done
        .iter()
        .filter_map(|a| match a {
            Action::Move {
                purpose: Purpose::AboveBin { .. } | Purpose::IntoBin { .. },
                gripper_deg,
                ..
            } => Some(*gripper_deg),
            _ => None,
        })
        .collect();
    assert_eq!(carried, vec![hold, hold]);
    d.feed(Outcome::Moved);
    assert_eq!(d.record(1).status, CubeStatus::Placed);
    d.play([See(vec![])]);
    d.finish();
    assert_eq!(
        (d.engine.grasp_attempts, d.engine.first_try_successes),
        (1, 1)
    );
    assert_eq!(d.record(1).attempts, 1);
    assert_reasons_honest(&d.engine);
}

/// Misses every grasp of one red cube: as many grasps as `[sort] max_attempts` allows (or the
/// `--max-retries` override), then the cube is given up with its reason.
fn miss_every_time(config: Config, max_attempts: Option<u32>, expected: u32) {
    let open = config.gripper.open_deg;
    let settle = config.pick.settle_ms;
    let mut d = Driver::new(config, MotionStyle::Planned, max_attempts);
    d.play([See(vec![cube("red", RED_XY)])]);
    for attempt in 1..=expected {
        assert_eq!(d.record(1).status, CubeStatus::Picking, "attempt {attempt}");
        // The check frame shows the cube nudged 3 mm by the miss: still the same cube.
        let nudged = [RED_XY[0] + 3.0 * f64::from(attempt), RED_XY[1]];
        d.play([missed(vec![cube("red", nudged)])]);
        assert_eq!(d.record(1).attempts, attempt);
        // After a miss: open the jaws at the survey pose, settle, look again.
        assert!(
            matches!(
                d.engine.next(),
                Some(Action::Move { purpose: Purpose::Release, gripper_deg, .. }) if *gripper_deg == open
            ),
            "after attempt {attempt}: {:?}",
            d.engine.next()
        );
        let log = d.engine.take_log();
        if attempt < expected {
            assert_eq!(d.record(1).status, CubeStatus::Queued);
            let retry = lines(&log, LogKind::Retry);
            assert_eq!(retry.len(), 1, "{log:?}");
            assert!(
                retry[0].contains(&format!("attempt {attempt} of {expected}")),
                "{retry:?}"
            );
        } else {
            assert_eq!(d.record(1).status, CubeStatus::Failed);
            let skip = lines(&log, LogKind::Skip);
            assert_eq!(skip.len(), 1, "{log:?}");
            assert!(skip[0].contains("giving up"), "{skip:?}");
        }
        d.feed(Outcome::Moved);
        assert_eq!(d.engine.next(), Some(&Action::Wait { ms: settle }));
        d.play([See(vec![cube("red", nudged)])]);
    }
    d.finish();
    let r = d.record(1);
    assert_eq!(
        d.engine.cubes().all().len(),
        1,
        "the nudged cube is the same cube"
    );
    assert_eq!(r.attempts, expected);
    assert_eq!(d.closings(1), expected as usize);
    assert_eq!(d.drops(1), 0);
    assert_eq!(d.engine.grasp_attempts, expected);
    assert_eq!(d.engine.first_try_successes, 0);
    assert_eq!(
        r.gave_up_reason(),
        Some(format!("not held after {expected} attempt(s)"))
    );
    // The later picks aimed at where the cube was last seen.
    assert_eq!(r.last_seen.top_mm[0], RED_XY[0] + 3.0 * f64::from(expected));
    assert_reasons_honest(&d.engine);
}

#[test]
fn grasps_are_retried_up_to_the_configured_max_attempts() {
    for n in [1, 2, 3] {
        miss_every_time(with_max_attempts(n), None, n);
    }
}

#[test]
fn the_max_retries_override_wins_over_the_config_and_is_at_least_one() {
    miss_every_time(with_max_attempts(3), Some(2), 2);
    miss_every_time(with_max_attempts(3), Some(0), 1);
}

#[test]
fn held_on_the_second_try_is_placed_but_not_a_first_try_success() {
    let mut d = Driver::planned(with_max_attempts(3));
    d.play([
        See(vec![cube("red", RED_XY), cube("blue", BLUE_XY)]),
        missed(vec![cube("red", RED_XY), cube("blue", BLUE_XY)]),
        // The same cube is tried again before the next one.
        See(vec![cube("red", RED_XY), cube("blue", BLUE_XY)]),
    ]);
    assert_eq!(d.record(1).status, CubeStatus::Picking);
    assert_eq!(d.record(2).status, CubeStatus::Queued);
    // Held; the check frame shows blue, so the run goes from the bin straight to blue.
    d.play([Grasp {
        held: true,
        board: Some(vec![cube("blue", BLUE_XY)]),
    }]);
    d.answer_until_move(|p| matches!(p, Purpose::AbovePick { cube } if cube.id == 2));
    d.play([held(), See(vec![])]);
    d.finish();
    assert_eq!(d.record(1).status, CubeStatus::Placed);
    assert_eq!(d.record(2).status, CubeStatus::Placed);
    assert_eq!((d.record(1).attempts, d.record(2).attempts), (2, 1));
    assert_eq!(d.engine.grasp_attempts, 3);
    assert_eq!(
        d.engine.first_try_successes, 1,
        "only blue on its first try"
    );
    assert_eq!((d.drops(1), d.drops(2)), (1, 1));
    assert_reasons_honest(&d.engine);
}

#[test]
fn a_miss_that_pushes_the_cube_away_never_blames_the_new_sighting() {
    // One attempt allowed. The miss shoves red 30 mm: beyond the match radius, so the check
    // frame's red is a new cube; the one tried is given up after its one attempt, and the new
    // one (never grasped) is picked next and never reported as "not held".
    let mut d = Driver::planned(with_max_attempts(1));
    let pushed = [RED_XY[0] + 30.0, RED_XY[1]];
    d.play([
        See(vec![cube("red", RED_XY)]),
        missed(vec![cube("red", pushed)]),
    ]);
    assert_eq!(d.engine.cubes().all().len(), 2);
    assert_eq!(d.record(2).attempts, 0);
    assert_eq!(d.record(2).gave_up_reason(), None);
    assert_reasons_honest(&d.engine);
    d.play([See(vec![cube("red", pushed)]), held(), See(vec![])]);
    d.finish();
    assert_eq!(d.record(1).status, CubeStatus::Failed);
    assert_eq!(d.record(2).status, CubeStatus::Placed);
    assert_eq!((d.record(1).attempts, d.record(2).attempts), (1, 1));
    assert_reasons_honest(&d.engine);
}

// ---------------------------------------------------------------------------------------------
// The grasp check at the lift pose
// ---------------------------------------------------------------------------------------------

/// The moves answered so far whose purpose `pick` accepts, in order.
fn moves_where(d: &Driver, pick: impl Fn(&Purpose) -> bool) -> Vec<Action> {
    d.done
        .iter()
        .filter(|a| matches!(a, Action::Move { purpose, .. } if pick(purpose)))
        .cloned()
        .collect()
}

#[test]
fn the_grasp_is_checked_at_the_lift_pose_with_what_it_expects() {
    let mut d = Driver::planned(config());
    let settle = d.config.pick.settle_ms;
    let hold = d.config.gripper.hold_deg;
    d.play([See(vec![cube("red", RED_XY), cube("blue", BLUE_XY)])]);
    let Some(Action::CheckGrasp {
        cube: tag,
        expected,
    }) = d.answer_until_question()
    else {
        panic!("no check: {:?}", d.done);
    };
    // Lift, settle, check: no trip to the survey pose between.
    let n = d.done.len();
    let Some(Action::Move {
        purpose: Purpose::Lift { .. },
        joints_deg: lift,
        ..
    }) = d.done.get(n - 2).cloned()
    else {
        panic!("{:?}", &d.done[n - 2..]);
    };
    assert_eq!(d.done[n - 1], Action::Wait { ms: settle });
    assert_eq!(
        moves_where(&d, |p| *p == Purpose::Survey).len(),
        1,
        "{:?}",
        d.done
    );
    // It expects the red cube, at the lift's joints, with the board's cubes to keep out.
    assert_eq!((tag.id, expected.color.as_str()), (1, "red"));
    assert_eq!(expected.joints_deg, lift);
    let board: Vec<[f64; 3]> = expected.board.iter().map(|s| s.top_mm).collect();
    assert_eq!(
        board,
        vec![[RED_XY[0], RED_XY[1], 30.0], [BLUE_XY[0], BLUE_XY[1], 30.0]]
    );
    // Held: the jaws relax right there, at the lift pose.
    d.play([held()]);
    let relax = d.answer_until_move(|p| matches!(p, Purpose::Relax { .. }));
    assert!(
        matches!(relax, Action::Move { joints_deg, gripper_deg, .. } if joints_deg == lift && gripper_deg == hold),
        "{relax:?}"
    );
}

#[test]
fn with_the_board_confirmed_from_the_lift_the_run_goes_from_bin_to_cube_and_looks_before_the_end() {
    let mut d = Driver::planned(config());
    let board = || {
        vec![
            cube("red", RED_XY),
            cube("blue", BLUE_XY),
            cube("green", GREEN_XY),
        ]
    };
    d.play([See(board())]);
    // Red is held; the lift's frame shows blue and green where the survey saw them (green
    // 4 mm off: still the same cube).
    let green_nudged = cube("green", [GREEN_XY[0] + 4.0, GREEN_XY[1]]);
    d.play([Grasp {
        held: true,
        board: Some(vec![cube("blue", BLUE_XY), green_nudged]),
    }]);
    // From red's bin straight to the next cube: no look between.
    d.answer_until_move(|p| matches!(p, Purpose::AbovePick { cube } if cube.id == 2));
    assert_eq!(moves_where(&d, |p| *p == Purpose::Survey).len(), 1);
    assert_eq!(
        d.record(3).last_seen.top_mm[0],
        GREEN_XY[0],
        "the survey's position is kept"
    );
    // Blue is held, and its lift's frame shows a red cube where none was known: the board
    // changed, so the run looks before the next pick.
    d.play([Grasp {
        held: true,
        board: Some(vec![cube("red", [300.0, 100.0])]),
    }]);
    let log = d.engine.take_log();
    assert!(
        log.iter().any(|l| l.text.contains("board changed")),
        "{log:?}"
    );
    d.play([See(vec![
        cube("green", GREEN_XY),
        cube("red", [300.0, 100.0]),
    ])]);
    assert_eq!(moves_where(&d, |p| *p == Purpose::Survey).len(), 2);
    d.play([
        Grasp {
            held: true,
            board: Some(vec![cube("red", [300.0, 100.0])]),
        },
        // The last lift's frame shows no board: it looks once more before it ends anyway.
        held(),
        See(vec![]),
    ]);
    d.finish();
    assert_eq!(moves_where(&d, |p| *p == Purpose::Survey).len(), 3);
    for id in 1..=4 {
        assert_eq!(d.record(id).status, CubeStatus::Placed, "#{id}");
    }
    assert_eq!(d.engine.first_try_successes, 4);
    assert_reasons_honest(&d.engine);
}

#[test]
fn a_cube_of_another_colour_caught_goes_to_its_own_bin_never_the_targets() {
    let mut d = Driver::planned(config());
    let (yellow_bin, green_bin) = (d.config.bins["yellow"], d.config.bins["green"]);
    // Green lies 30 mm beside the yellow cube aimed at: the jaws take it instead.
    let green_xy = [RED_XY[0], RED_XY[1] + 30.0];
    d.play([
        See(vec![cube("yellow", RED_XY), cube("green", green_xy)]),
        Caught("green"),
    ]);
    let log = d.engine.take_log();
    let retry = lines(&log, LogKind::Retry);
    assert!(
        retry.len() == 1 && retry[0].contains("caught green cube #2 instead"),
        "{log:?}"
    );
    assert_eq!(
        d.record(1).status,
        CubeStatus::Queued,
        "yellow is tried again"
    );
    assert_eq!(
        d.record(2).status,
        CubeStatus::Verified,
        "green is in the jaws"
    );
    // Green goes to the green bin; then the run looks again before the next pick.
    let drop = d.answer_until_move(|p| matches!(p, Purpose::OpenJaws { .. }));
    let Action::Move {
        purpose: Purpose::OpenJaws { cube: dropped },
        tool_mm,
        ..
    } = &drop
    else {
        panic!("{drop:?}")
    };
    assert_eq!(dropped.id, 2);
    let off = |bin: [f64; 3]| (tool_mm[0] - bin[0]).hypot(tool_mm[1] - bin[1]);
    assert!(
        off(green_bin) < 1.0 && off(yellow_bin) > 100.0,
        "{tool_mm:?}"
    );
    d.play([See(vec![cube("yellow", RED_XY)]), held(), See(vec![])]);
    d.finish();
    assert_eq!(d.record(1).status, CubeStatus::Placed);
    assert_eq!(d.record(2).status, CubeStatus::Placed);
    assert_eq!((d.record(1).attempts, d.record(2).attempts), (2, 0));
    assert_eq!((d.drops(1), d.drops(2)), (1, 1));
    assert_eq!(
        d.engine.first_try_successes, 0,
        "yellow on its second closing"
    );
    // Every drop of the yellow cube was over the yellow bin.
    for a in moves_where(
        &d,
        |p| matches!(p, Purpose::OpenJaws { cube } if cube.id == 1),
    ) {
        let Action::Move { tool_mm, .. } = a else {
            panic!("not a move: {a:?}")
        };
        assert!((tool_mm[0] - yellow_bin[0]).hypot(tool_mm[1] - yellow_bin[1]) < 1.0);
    }
    assert_reasons_honest(&d.engine);
}

#[test]
fn a_lift_view_that_cannot_tell_is_checked_again_from_the_survey_pose() {
    let mut d = Driver::planned(config());
    let (closed, open) = (d.config.gripper.closed_deg, d.config.gripper.open_deg);
    let survey_deg = d.config.poses.survey_deg;
    d.play([
        See(vec![cube("red", RED_XY), cube("blue", BLUE_XY)]),
        Undecided,
    ]);
    // To the survey pose with the jaws still closed, and the same check there.
    let Some(Action::CheckGrasp {
        cube: tag,
        expected,
    }) = d.answer_until_question()
    else {
        panic!("{:?}", d.engine.next());
    };
    assert_eq!((tag.id, expected.joints_deg), (1, survey_deg));
    let back = moves_where(&d, |p| *p == Purpose::Survey);
    assert!(
        matches!(back.last(), Some(Action::Move { gripper_deg, .. }) if *gripper_deg == closed),
        "{back:?}"
    );
    assert_eq!(
        (d.record(1).attempts, d.closings(1)),
        (1, 1),
        "no new closing"
    );
    d.play([held()]);
    assert_eq!(d.record(1).status, CubeStatus::Verified);
    // Blue: undecided at the lift and at the survey pose too: not held, tried again.
    d.play([See(vec![cube("blue", BLUE_XY)]), Undecided, Undecided]);
    assert!(
        matches!(d.engine.next(), Some(Action::Move { purpose: Purpose::Release, gripper_deg, .. }) if *gripper_deg == open),
        "{:?}",
        d.engine.next()
    );
    assert_eq!(d.record(2).status, CubeStatus::Queued);
    d.play([See(vec![cube("blue", BLUE_XY)]), held(), See(vec![])]);
    d.finish();
    assert_eq!((d.record(1).attempts, d.record(2).attempts), (1, 2));
    assert_eq!(d.engine.first_try_successes, 1);
    assert_reasons_honest(&d.engine);
}

#[test]
fn a_caught_cube_of_a_colour_without_a_bin_is_put_back_where_it_was_taken() {
    let mut d = Driver::planned(config());
    let open = d.config.gripper.open_deg;
    d.play([See(vec![cube("yellow", RED_XY)])]);
    let grasp = d.answer_until_move(|p| matches!(p, Purpose::Descend { .. }));
    let Action::Move {
        joints_deg: grasp_deg,
        ..
    } = grasp
    else {
        panic!("not a move: {grasp:?}")
    };
    d.play([Caught("purple")]);
    // A purple cube no survey had told apart: a new cube, lowered back and let go there.
    assert_eq!(d.record(2).last_seen.color, "purple");
    let back = d.answer_until_move(|p| matches!(p, Purpose::PutBack { .. }));
    assert!(matches!(back, Action::Move { joints_deg, .. } if joints_deg == grasp_deg));
    d.feed(Outcome::Moved);
    assert!(
        matches!(d.engine.next(), Some(Action::Move { purpose: Purpose::Release, joints_deg, gripper_deg, .. }) if *joints_deg == grasp_deg && *gripper_deg == open),
        "{:?}",
        d.engine.next()
    );
    d.play([See(vec![cube("yellow", RED_XY), cube("purple", RED_XY)])]);
    d.play([held(), See(vec![cube("purple", RED_XY)])]);
    d.finish();
    assert_eq!(d.record(1).status, CubeStatus::Placed);
    let why = d.record(2).gave_up_reason().unwrap_or_default();
    assert!(why.contains("no bin for colour purple"), "{why}");
    assert_eq!(d.drops(2), 0, "never into a bin");
    assert_reasons_honest(&d.engine);
}

// ---------------------------------------------------------------------------------------------
// Cubes given up
// ---------------------------------------------------------------------------------------------

#[test]
fn a_cube_that_cannot_be_picked_or_placed_is_skipped_with_its_reason() {
    let mut d = Driver::planned(config());
    let board = || {
        vec![
            cube("green", FAR_XY),
            cube("purple", BLUE_XY),
            cube("red", RED_XY),
        ]
    };
    d.play([See(board())]);
    // Neither the far cube nor the one without a bin is tried: red is.
    assert!(matches!(
        d.engine.next(),
        Some(Action::Move { purpose: Purpose::AbovePick { cube }, .. }) if cube.id == 3
    ));
    let log = d.engine.take_log();
    assert_eq!(lines(&log, LogKind::Skip).len(), 2, "{log:?}");
    d.play([held(), See(board()[..2].to_vec())]);
    d.finish();
    let far = d.record(1).gave_up_reason().unwrap_or_default();
    assert!(far.contains("out of reach"), "{far}");
    let purple = d.record(2).gave_up_reason().unwrap_or_default();
    assert!(purple.contains("no bin for colour purple"), "{purple}");
    assert_eq!(d.record(3).status, CubeStatus::Placed);
    assert_eq!((d.record(1).attempts, d.record(2).attempts), (0, 0));
    assert_eq!(d.engine.grasp_attempts, 1);
    assert_eq!(
        d.engine.cubes().all().len(),
        3,
        "skipped cubes seen again are the same"
    );
    assert_reasons_honest(&d.engine);
}

#[test]
fn the_original_motion_gives_every_cube_left_at_the_end_a_reason() {
    // Two rounds allowed; the (blind) original drops nothing in the bins this time: the same
    // cube is seen again after each round. Whatever is left when it finishes says why.
    let mut d = Driver::new(with_max_attempts(2), MotionStyle::Original, None);
    d.play([See(vec![cube("red", RED_XY)])]);
    d.play([See(vec![cube("red", RED_XY)])]);
    d.play([See(vec![cube("red", RED_XY)])]);
    d.finish();
    assert_eq!(d.engine.grasp_attempts, 2);
    let left: Vec<&CubeRecord> = d
        .engine
        .cubes()
        .all()
        .iter()
        .filter(|r| matches!(r.status, CubeStatus::Queued | CubeStatus::Picking))
        .collect();
    assert!(left.is_empty(), "left without a reason: {left:?}");
    let given_up: Vec<String> = d
        .engine
        .cubes()
        .all()
        .iter()
        .filter_map(CubeRecord::gave_up_reason)
        .collect();
    assert_eq!(given_up.len(), 1, "{:#?}", d.engine.cubes().all());
    assert!(given_up[0].contains("2 round"), "{given_up:?}");
    assert_reasons_honest(&d.engine);
}

// ---------------------------------------------------------------------------------------------
// Abort, fault, halt, resume
// ---------------------------------------------------------------------------------------------

/// Where a run can be when the operator aborts it.
#[derive(Debug, Clone, Copy)]
enum Stop {
    BeforeTheFirstMove,
    WaitingToLook,
    Descending,
    CheckingTheGrasp,
    CarryingToTheBin,
    RetryingAfterAMiss,
    Faulted,
    Finished,
}

fn drive_to(stop: Stop) -> Driver {
    let mut d = Driver::planned(config());
    let board = || vec![cube("red", RED_XY), cube("green", GREEN_XY)];
    match stop {
        Stop::BeforeTheFirstMove => {}
        Stop::WaitingToLook => {
            d.answer_until_question();
        }
        Stop::Descending => {
            d.play([See(board())]);
            d.answer_until_move(|p| matches!(p, Purpose::Descend { .. }));
        }
        Stop::CheckingTheGrasp => {
            d.play([See(board())]);
            d.answer_until_question();
        }
        Stop::CarryingToTheBin => {
            d.play([See(board()), held()]);
            d.answer_until_move(|p| matches!(p, Purpose::IntoBin { .. }));
        }
        Stop::RetryingAfterAMiss => {
            d.play([See(board()), missed(board())]);
        }
        Stop::Faulted => {
            d.play([See(board())]);
            d.answer_until_move(|p| matches!(p, Purpose::Lift { .. }));
            d.feed(Outcome::Failed {
                error: ActionError::Bus(BusError::TimedOut {
                    waiting_for: "READY",
                    after_ms: 5000,
                }),
                pose_known: true,
            });
        }
        Stop::Finished => {
            d.play([See(vec![])]);
            d.finish();
        }
    }
    d
}

#[test]
fn abort_ends_the_run_in_every_state() {
    for stop in [
        Stop::BeforeTheFirstMove,
        Stop::WaitingToLook,
        Stop::Descending,
        Stop::CheckingTheGrasp,
        Stop::CarryingToTheBin,
        Stop::RetryingAfterAMiss,
        Stop::Faulted,
    ] {
        let mut d = drive_to(stop);
        let was_faulted = matches!(d.state(), EngineState::Faulted(_));
        assert!(
            d.engine.next().is_some() || was_faulted,
            "{stop:?}: something planned"
        );
        d.engine.take_log();
        let cubes_before = d.engine.cubes().all().to_vec();
        let attempts_before = d.engine.grasp_attempts;
        d.engine.abort();
        assert_eq!(*d.state(), EngineState::Aborted, "{stop:?}");
        assert_eq!(d.engine.next(), None, "{stop:?}");
        assert_eq!(d.engine.planned().count(), 0, "{stop:?}");
        let log = d.engine.take_log();
        assert!(
            log.iter().any(|l| l.text.contains("aborted")),
            "{stop:?}: {log:?}"
        );
        // Nothing revives it or changes what it knew: a late answer, a resume, a halt.
        d.engine.feed(Outcome::Moved);
        d.engine
            .feed(Outcome::Looked(survey(vec![cube("blue", BLUE_XY)])));
        d.engine.resume(ArmJointsDeg::default(), 0.0);
        d.engine.halt(reset());
        assert_eq!(*d.state(), EngineState::Aborted, "{stop:?}");
        assert_eq!(d.engine.next(), None, "{stop:?}");
        assert_eq!(d.engine.cubes().all(), cubes_before.as_slice(), "{stop:?}");
        assert_eq!(d.engine.grasp_attempts, attempts_before, "{stop:?}");
        assert_eq!(
            d.engine.faults.len(),
            usize::from(was_faulted),
            "{stop:?}: {:?}",
            d.engine.faults
        );
        // A second abort says nothing more.
        d.engine.abort();
        assert!(d.engine.take_log().is_empty(), "{stop:?}");
    }
}

#[test]
fn abort_after_the_run_finished_leaves_it_finished() {
    let mut d = drive_to(Stop::Finished);
    d.engine.take_log();
    d.engine.abort();
    assert_eq!(*d.state(), EngineState::Finished);
    assert!(d.engine.take_log().is_empty());
}

#[test]
fn a_bus_fault_mid_pick_stops_the_run_and_resume_surveys_again() {
    let mut d = Driver::planned(config());
    let open = d.config.gripper.open_deg;
    let settle = d.config.pick.settle_ms;
    let survey_deg = d.config.poses.survey_deg;
    let board = || vec![cube("red", RED_XY), cube("blue", BLUE_XY)];
    d.play([See(board())]);
    let descend = d.answer_until_move(|p| matches!(p, Purpose::Descend { .. }));
    d.feed(Outcome::Failed {
        error: ActionError::Bus(reset()),
        pose_known: false,
    });
    let EngineState::Faulted(fault) = d.state().clone() else {
        panic!("{:?}", d.state());
    };
    // The bus's own error is kept, as the fault's cause.
    let Fault::Failed {
        action,
        error: ActionError::Bus(BusError::Reset(ResetEvidence::ReadyWhileIdle)),
        pose_known: false,
    } = &fault
    else {
        panic!("{fault:?}");
    };
    assert_eq!(**action, descend);
    let why = fault.to_string();
    assert!(why.contains(&descend.to_string()), "{why}");
    assert!(why.contains(&reset().to_string()), "{why}");
    assert!(why.contains("the pose is unknown"), "{why}");
    assert_eq!(d.engine.faults, vec![fault.clone()]);
    assert_eq!(d.engine.next(), None);
    assert_eq!(d.record(1).status, CubeStatus::Picking);

    d.engine.take_log();
    d.engine.resume(survey_deg, open);
    assert_eq!(*d.state(), EngineState::Running);
    assert_eq!(d.record(1).status, CubeStatus::Queued, "back in the queue");
    let log = d.engine.take_log();
    assert!(log.iter().any(|l| l.text.contains("resumed")), "{log:?}");
    // It surveys again (jaws open) before anything else: no stale pick step survives.
    let next: Vec<Action> = d
        .engine
        .next()
        .into_iter()
        .chain(d.engine.planned())
        .cloned()
        .collect();
    assert!(
        matches!(&next[..], [
            Action::Move { purpose: Purpose::Survey, gripper_deg, .. },
            Action::Wait { ms },
            Action::Look,
        ] if *gripper_deg == open && *ms == settle),
        "{next:?}"
    );
    // The same cube is picked again: its second attempt.
    d.play([See(board())]);
    assert!(matches!(
        d.engine.next(),
        Some(Action::Move { purpose: Purpose::AbovePick { cube }, .. }) if cube.id == 1
    ));
    d.play([
        held(),
        See(vec![cube("blue", BLUE_XY)]),
        held(),
        See(vec![]),
    ]);
    d.finish();
    assert_eq!(d.engine.faults.len(), 1);
    assert_eq!((d.record(1).attempts, d.record(2).attempts), (2, 1));
    assert_eq!(d.engine.first_try_successes, 1);
    assert_eq!((d.drops(1), d.drops(2)), (1, 1));
    assert_reasons_honest(&d.engine);
}

#[test]
fn resume_after_a_fault_while_carrying_puts_the_cube_back_in_the_queue() {
    let mut d = drive_to(Stop::CarryingToTheBin);
    assert_eq!(d.record(1).status, CubeStatus::Verified);
    d.feed(Outcome::Failed {
        error: ActionError::Bus(reset()),
        pose_known: false,
    });
    assert!(matches!(d.state(), EngineState::Faulted(_)));
    d.engine.resume(ArmJointsDeg::default(), 0.0);
    // The jaws may no longer hold it: not "verified" any more, wherever it is now.
    assert_eq!(d.record(1).status, CubeStatus::Queued);
    // Seen where it was picked from: picked again. Not seen: unseen, not chased.
    d.play([See(vec![cube("green", GREEN_XY)])]);
    assert_eq!(d.record(1).status, CubeStatus::Unseen);
    assert!(matches!(
        d.engine.next(),
        Some(Action::Move { purpose: Purpose::AbovePick { cube }, .. }) if cube.id == 2
    ));
    d.play([held(), See(vec![cube("red", RED_XY)])]);
    assert!(matches!(
        d.engine.next(),
        Some(Action::Move { purpose: Purpose::AbovePick { cube }, .. }) if cube.id == 1
    ));
    d.play([held(), See(vec![])]);
    d.finish();
    assert_eq!(d.record(1).status, CubeStatus::Placed);
    assert_eq!(d.record(2).status, CubeStatus::Placed);
    assert_eq!(d.drops(1), 1);
}

#[test]
fn resume_clears_the_failed_look_count() {
    let mut d = Driver::planned(config());
    d.play([Blind("no frame"), Blind("no frame"), Blind("no frame")]);
    assert!(matches!(d.state(), EngineState::Faulted(_)));
    d.engine.resume(ArmJointsDeg::default(), 0.0);
    d.play([Blind("no frame"), Blind("no frame")]);
    assert_eq!(*d.state(), EngineState::Running);
    d.play([Blind("no frame")]);
    assert!(matches!(d.state(), EngineState::Faulted(_)));
    assert_eq!(d.engine.faults.len(), 2);
}

#[test]
fn resume_does_nothing_unless_faulted() {
    let mut d = drive_to(Stop::Descending);
    let before: Vec<Action> = d.engine.planned().cloned().collect();
    let next = d.engine.next().cloned();
    d.engine.take_log();
    d.engine.resume(ArmJointsDeg::default(), 0.0);
    assert_eq!(d.engine.next().cloned(), next);
    assert_eq!(d.engine.planned().cloned().collect::<Vec<_>>(), before);
    assert_eq!(d.record(1).status, CubeStatus::Picking);
    assert!(d.engine.take_log().is_empty());

    let mut d = drive_to(Stop::Finished);
    d.engine.resume(ArmJointsDeg::default(), 0.0);
    assert_eq!(*d.state(), EngineState::Finished);
    assert_eq!(d.engine.next(), None);
}

#[test]
fn halt_faults_a_waiting_run_from_outside_and_resume_leaves_it() {
    let why = format!(
        "the bus halted while the run waited ({}): the pose is unknown",
        reset()
    );
    for stop in [
        Stop::WaitingToLook,
        Stop::CheckingTheGrasp,
        Stop::Descending,
    ] {
        let mut d = drive_to(stop);
        let picking = d.engine.cubes().all().first().map(|r| r.status.clone());
        d.engine.take_log();
        d.engine.halt(reset());
        let fault = Fault::Halted(reset());
        assert_eq!(*d.state(), EngineState::Faulted(fault.clone()), "{stop:?}");
        assert_eq!(d.engine.faults, vec![fault], "{stop:?}");
        assert_eq!(d.engine.next(), None, "{stop:?}");
        let log = d.engine.take_log();
        assert_eq!(lines(&log, LogKind::Fault), vec![why.as_str()], "{stop:?}");
        // The question it waited on is not answered by a late outcome.
        d.engine.feed(Outcome::Looked(survey(vec![])));
        assert!(matches!(d.state(), EngineState::Faulted(_)), "{stop:?}");
        // Halting again records no second fault.
        d.engine.halt(BusError::TimedOut {
            waiting_for: "READY",
            after_ms: 5000,
        });
        assert_eq!(d.engine.faults.len(), 1, "{stop:?}");

        d.engine.resume(ArmJointsDeg::default(), 0.0);
        assert_eq!(*d.state(), EngineState::Running, "{stop:?}");
        assert!(
            matches!(
                d.engine.next(),
                Some(Action::Move {
                    purpose: Purpose::Survey,
                    ..
                })
            ),
            "{stop:?}: {:?}",
            d.engine.next()
        );
        if picking == Some(CubeStatus::Picking) {
            assert_eq!(d.record(1).status, CubeStatus::Queued, "{stop:?}");
        }
        d.play([See(vec![cube("red", RED_XY)])]);
        assert!(
            matches!(
                d.engine.next(),
                Some(Action::Move { purpose: Purpose::AbovePick { cube }, .. }) if cube.id == 1
            ),
            "{stop:?}"
        );
    }
}

#[test]
fn halt_leaves_a_finished_or_aborted_run_alone() {
    let mut d = drive_to(Stop::Finished);
    d.engine.halt(reset());
    assert_eq!(*d.state(), EngineState::Finished);
    assert!(d.engine.faults.is_empty());

    let mut d = drive_to(Stop::WaitingToLook);
    d.engine.abort();
    d.engine.halt(reset());
    assert_eq!(*d.state(), EngineState::Aborted);
    assert!(d.engine.faults.is_empty());
}

// ---------------------------------------------------------------------------------------------
// Outcomes that do not answer the action
// ---------------------------------------------------------------------------------------------

#[test]
fn an_outcome_that_does_not_answer_the_action_faults_with_both_named() {
    let looked = || Outcome::Looked(survey(vec![cube("red", RED_XY)]));
    let cases: Vec<(Stop, Outcome)> = vec![
        (Stop::BeforeTheFirstMove, looked()),
        (Stop::BeforeTheFirstMove, Outcome::Waited),
        (Stop::WaitingToLook, Outcome::Moved),
        (
            Stop::WaitingToLook,
            Outcome::Checked {
                verdict: GraspVerdict {
                    held: true,
                    detail: "area 4210 px".into(),
                    wrong_color: None,
                    undecided: false,
                },
                board: None,
            },
        ),
        (
            Stop::CheckingTheGrasp,
            Outcome::LookFailed(no_board("no frame")),
        ),
        (Stop::CheckingTheGrasp, looked()),
        (Stop::Descending, Outcome::Waited),
    ];
    for (stop, outcome) in cases {
        let mut d = drive_to(stop);
        let action = d.engine.next().cloned().unwrap();
        let cubes_before = d.engine.cubes().all().to_vec();
        let said = outcome.to_string();
        d.feed(outcome);
        let EngineState::Faulted(fault) = d.state().clone() else {
            panic!("{stop:?}: '{said}' for '{action}' gave {:?}", d.state());
        };
        assert!(
            matches!(&fault, Fault::Unanswered { action: a, .. } if **a == action),
            "{fault:?}"
        );
        let why = fault.to_string();
        assert!(why.contains(&format!("'{action}'")), "{why}");
        assert!(why.contains(&format!("'{said}'")), "{why}");
        // One line, short enough to read: not a dump of the survey.
        assert!(!why.contains('\n') && !why.contains("Sighting"), "{why}");
        assert_eq!(d.engine.faults, vec![fault.clone()], "{stop:?}");
        assert_eq!(d.engine.next(), None);
        assert_eq!(
            d.engine.cubes().all(),
            cubes_before.as_slice(),
            "{stop:?}: the wrong outcome was not taken in"
        );
    }
}

#[test]
fn a_failed_action_faults_naming_the_action_and_whether_the_pose_is_known() {
    for pose_known in [true, false] {
        let mut d = drive_to(Stop::CheckingTheGrasp);
        let action = d.engine.next().cloned().unwrap();
        d.feed(Outcome::Failed {
            error: ActionError::GraspCheck(LookError::Frame(FrameError::RecordingEnded)),
            pose_known,
        });
        let EngineState::Faulted(fault) = d.state().clone() else {
            panic!("{:?}", d.state());
        };
        let why = fault.to_string();
        assert!(why.starts_with(&action.to_string()), "{why}");
        assert!(
            why.contains("grasp check: the recording has no more frames"),
            "{why}"
        );
        assert_eq!(why.contains("the pose is unknown"), !pose_known, "{why}");
    }
}

// ---------------------------------------------------------------------------------------------
// The headless runner's answers
// ---------------------------------------------------------------------------------------------

struct SimOnly {
    bus: ServoBus<SimRig>,
}

impl RunRig for SimOnly {
    type Link = SimRig;
    fn bus(&mut self) -> &mut ServoBus<SimRig> {
        &mut self.bus
    }
    fn wait_ms(&mut self, _: u64) {}
    fn frame(&mut self) -> Result<Frame, FrameError> {
        Err(FrameError::Camera(CameraError::Closed))
    }
}

#[test]
fn a_move_the_gate_refuses_fails_saying_so_once() {
    let config = config();
    let sim = SimRig::new(&config, &SimOptions::from_sim(config.sim.as_ref().unwrap())).unwrap();
    let truth = sim.truth();
    let bus = ServoBus::open(sim, BusSettings::from_config(&config)).unwrap();
    let mut rig = SimOnly { bus };
    let gate = Gate::from_config(&config);
    let mut eyes = PerfectEyes {
        truth,
        size_mm: config.vision.cube_size_mm,
    };
    let max_base = config.joints.base.max_deg;
    let beyond = Action::Move {
        joints_deg: [max_base + 5.0, 0.0, 0.0, 0.0, -10.0],
        gripper_deg: config.gripper.open_deg,
        purpose: Purpose::Survey,
        tool_mm: [0.0, 0.0, 0.0],
        candidate: None,
    };
    let outcome = execute(&mut rig, &gate, &mut eyes, &beyond, &config.poses.home_deg);
    let Outcome::Failed {
        error: error @ ActionError::Refused(refusal),
        pose_known,
    } = &outcome
    else {
        panic!("{outcome:?}");
    };
    assert!(*pose_known, "nothing was sent");
    // The gate's refusal is the error's cause, and its text is the error's, said once.
    let source = std::error::Error::source(error).map(|s| s.to_string());
    assert_eq!(source, Some(refusal.to_string()));
    let error = error.to_string();
    assert_eq!(error, refusal.to_string());
    assert_eq!(
        error.matches("refused by the safety gate").count(),
        1,
        "{error}"
    );
    assert!(error.contains("base"), "{error}");
    // And the engine's fault line says it once too, with the refusal as its cause's cause.
    let mut d = Driver::planned(config.clone());
    d.feed(outcome.clone());
    let EngineState::Faulted(fault) = d.state().clone() else {
        panic!("{:?}", d.state());
    };
    let cause = std::error::Error::source(&fault)
        .and_then(std::error::Error::source)
        .map(|s| s.to_string());
    assert_eq!(cause, Some(refusal.to_string()));
    let why = fault.to_string();
    assert_eq!(
        why.matches("refused by the safety gate").count(),
        1,
        "{why}"
    );
    // A look without a frame is a failed look with the camera's reason, not a fault.
    let look = execute(
        &mut rig,
        &gate,
        &mut eyes,
        &Action::Look,
        &config.poses.home_deg,
    );
    assert_eq!(
        look,
        Outcome::LookFailed(LookError::Frame(FrameError::Camera(CameraError::Closed)))
    );
    assert_eq!(
        look.to_string(),
        "survey failed: the camera source has stopped"
    );
}
