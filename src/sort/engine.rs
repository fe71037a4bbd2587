//! The sort run as a pure state machine. [`Engine::next`] is the planned action; whoever drives
//! the run (the console one key at a time, a headless run continuously) carries it out with the
//! bus and the camera and hands the result to [`Engine::feed`], which plans what follows. The
//! engine never blocks, never does I/O and never sees the simulator's truth.
//!
//! A cycle: survey (move, settle, look) → choose a cube → above it, descend, close, lift → check
//! the grasp right there, at the lift pose → held: relax the jaws, carry it to its bin, drop
//! it; a cube of another colour: into its own bin (or back where it was); not held: open, look
//! again and retry, up to `sort.max_attempts` (`engine/check.rs`). With `sort.visual_servo` the
//! jaws look at the cube from the approach point first and the target is corrected until the
//! cube lies within tolerance below them (`engine/align.rs`). From the bin straight on to the next
//! cube when the check's frame confirmed the board near the pick; a look at the survey pose
//! before the first pick, after a grasp that failed, when the board changed, and before the run
//! ends. A bus fault stops everything until [`Engine::resume`].

use super::action::{Action, CubeTag, Outcome, Purpose};
use super::cubes::{CubeStatus, Cubes};
use super::failure::Fault;
use super::observe::{GraspExpectation, Survey};
use super::plan::{PickPlan, PlacePlan, Planner, Waypoint};
use crate::config::Config;
use crate::joint::ArmJointsDeg;
use std::collections::VecDeque;

mod align;
mod check;

/// How the arm moves between the places a pick needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionStyle {
    /// Straight to each waypoint, no detours, a grasp check and retries.
    Planned,
    /// The paper's sequence: vertical home before every move, one joint at a time, fixed
    /// pauses, every cube of one frame, no grasp check; the round repeats for the cubes still
    /// on the board, up to `max_attempts` rounds (for comparing cycle times).
    Original,
}

/// The paper's pauses, ms (`--motion original` only; from the authors' host program).
const ORIGINAL_AFTER_SURVEY_MS: u64 = 2000;
const ORIGINAL_AFTER_HOME_MS: u64 = 2000;
const ORIGINAL_AFTER_REACH_MS: u64 = 1000;
const ORIGINAL_AFTER_JAWS_MS: u64 = 500;
const ORIGINAL_NOTHING_FOUND_MS: u64 = 1000;
/// The original's joint order for a joint-by-joint move: shoulder, elbow, wrist, base, roll.
const ORIGINAL_JOINT_ORDER: [(usize, &str); 5] = [
    (1, "shoulder"),
    (2, "elbow"),
    (3, "wrist pitch"),
    (0, "base"),
    (4, "wrist roll"),
];
/// Surveys in a row that may fail before the run faults.
const LOOKS_BEFORE_FAULT: u32 = 3;

#[derive(Debug, Clone, PartialEq)]
pub enum EngineState {
    Running,
    /// Stopped by a fault: nothing more is planned until [`Engine::resume`].
    Faulted(Fault),
    Finished,
    Aborted,
}

/// One line of the run's log: grasp checks with their numbers, retries with reasons, faults.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    pub kind: LogKind,
    pub text: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogKind {
    Info,
    Grasp,
    Retry,
    Skip,
    Fault,
}

pub struct Engine {
    planner: Planner,
    style: MotionStyle,
    survey_deg: ArmJointsDeg,
    home_deg: ArmJointsDeg,
    open_deg: f64,
    closed_deg: f64,
    hold_deg: f64,
    settle_ms: u64,
    match_radius_mm: f64,
    caught_radius_mm: f64,
    pick_z_mm: f64,
    max_attempts: u32,
    verify_grasp: bool,
    /// `[sort] visual_servo` and its settings.
    visual_servo: bool,
    servo: crate::config::VisualServo,
    /// The visual servo of the grasp under way, between its looks.
    aligning: Option<align::Aligning>,
    /// The looks that measured the cube against the jaws they saw (`servo.learn_joints`):
    /// what the run's estimate of the joint errors is fitted to.
    joint_samples: Vec<super::joint_error::Sample>,
    /// Cube edge, mm (a sighting's top face to its centre).
    cube_mm: f64,
    cubes: Cubes,
    queue: VecDeque<Action>,
    /// The cube being picked, if any, and the plan of its pick.
    current: Option<usize>,
    pick: Option<PickPlan>,
    /// A grasp failed since the last look: look again before the next pick.
    look_before_next: bool,
    /// The pose and gripper the last finished move commanded.
    pose_deg: ArmJointsDeg,
    gripper_deg: f64,
    state: EngineState,
    failed_looks: u32,
    original_rounds: u32,
    /// The last grasp check's frame showed the board: the cube list is fresh.
    fresh_board: bool,
    log: Vec<LogLine>,
    /// Grasps tried, and cubes held on their first try.
    pub grasp_attempts: u32,
    pub first_try_successes: u32,
    /// The visual servo's looks at the approach point, and the grasps it ended (each
    /// descended within tolerance, at the cap or unmeasured).
    pub align_looks: u32,
    pub aligned_grasps: u32,
    /// Every fault of the run in order, each with its cause (the report prints their text).
    pub faults: Vec<Fault>,
}

impl Engine {
    /// The operator tuned the offsets: plans from now on check reach with `config`'s. The
    /// actions already queued are joint angles, which the offsets do not change.
    pub fn retune(&mut self, config: &Config) {
        let cost = self.planner.cost();
        self.planner = Planner::from_config(config);
        self.planner.set_cost(cost);
        // The looks were taken through the old offsets: the run learns afresh.
        self.joint_samples.clear();
    }

    /// Plans for the firmware the bus talks to: ours moves every joint at once, so routes are
    /// chosen by the slowest joint's time; the original's by the summed travel.
    pub fn plan_for(&mut self, firmware: &crate::servo::FirmwareId) {
        self.planner.set_cost(if firmware.is_visarm() {
            super::plan::RouteCost::Time
        } else {
            super::plan::RouteCost::Travel
        });
    }

    /// A run for `config`'s rig that begins with a survey; the arm counts as at the home pose,
    /// open, until [`Engine::set_pose`] says where the bus found it. `max_attempts` overrides
    /// `sort.max_attempts`.
    pub fn new(config: &Config, style: MotionStyle, max_attempts: Option<u32>) -> Engine {
        let mut e = Engine {
            planner: Planner::from_config(config),
            style,
            survey_deg: config.poses.survey_deg,
            home_deg: config.poses.home_deg,
            open_deg: config.gripper.open_deg,
            closed_deg: config.gripper.closed_deg,
            hold_deg: config.gripper.hold_deg,
            settle_ms: config.pick.settle_ms,
            match_radius_mm: config.pick.match_radius_mm,
            caught_radius_mm: config.pick.caught_radius_mm,
            pick_z_mm: config.motion.pick_z_mm,
            max_attempts: max_attempts.unwrap_or(config.sort.max_attempts).max(1),
            verify_grasp: config.sort.verify_grasp,
            visual_servo: config.sort.visual_servo,
            servo: config.sort.servo.clone(),
            aligning: None,
            joint_samples: Vec::new(),
            cube_mm: config.vision.cube_size_mm,
            cubes: Cubes::default(),
            queue: VecDeque::new(),
            current: None,
            pick: None,
            look_before_next: false,
            pose_deg: config.poses.home_deg,
            gripper_deg: config.gripper.open_deg,
            state: EngineState::Running,
            failed_looks: 0,
            original_rounds: 0,
            fresh_board: false,
            log: Vec::new(),
            grasp_attempts: 0,
            first_try_successes: 0,
            align_looks: 0,
            aligned_grasps: 0,
            faults: Vec::new(),
        };
        e.queue_survey();
        e
    }

    /// The arm's pose when the run starts (or after a resume), from the bus.
    pub fn set_pose(&mut self, pose_deg: ArmJointsDeg, gripper_deg: f64) {
        self.pose_deg = pose_deg;
        self.gripper_deg = gripper_deg;
    }

    /// The planned action, if the run is going.
    pub fn next(&self) -> Option<&Action> {
        match self.state {
            EngineState::Running => self.queue.front(),
            _ => None,
        }
    }

    /// The actions after the next one, for the console's preview.
    pub fn planned(&self) -> impl Iterator<Item = &Action> {
        self.queue.iter().skip(1)
    }

    pub fn state(&self) -> &EngineState {
        &self.state
    }

    pub fn cubes(&self) -> &Cubes {
        &self.cubes
    }

    /// The log lines since the last call.
    pub fn take_log(&mut self) -> Vec<LogLine> {
        std::mem::take(&mut self.log)
    }

    /// What carrying out [`Engine::next`] gave.
    pub fn feed(&mut self, outcome: Outcome) {
        if self.state != EngineState::Running {
            return;
        }
        let Some(action) = self.queue.pop_front() else {
            return;
        };
        match (action, outcome) {
            (action, Outcome::Failed { error, pose_known }) => self.fault(Fault::Failed {
                action: Box::new(action),
                error,
                pose_known,
            }),
            (
                Action::Move {
                    joints_deg,
                    gripper_deg,
                    purpose,
                    ..
                },
                Outcome::Moved,
            ) => {
                self.pose_deg = joints_deg;
                self.gripper_deg = gripper_deg;
                match purpose {
                    Purpose::OpenJaws { cube } => {
                        if let Some(r) = self.cubes.get_mut(cube.id) {
                            r.status = CubeStatus::Placed;
                        }
                        self.say(LogKind::Info, format!("{cube} dropped in its bin"));
                        if self.current == Some(cube.id) {
                            self.current = None;
                        }
                    }
                    Purpose::LeaveBin { .. } => self.after_place(),
                    _ => {}
                }
            }
            (Action::Wait { .. }, Outcome::Waited) => {}
            (Action::Look, Outcome::Looked(survey)) => self.looked(&survey),
            (Action::Look, Outcome::LookFailed(why)) => {
                self.failed_looks += 1;
                if self.failed_looks >= LOOKS_BEFORE_FAULT {
                    self.fault(Fault::Blind {
                        looks: self.failed_looks,
                        last: why,
                    });
                } else {
                    self.say(
                        LogKind::Retry,
                        format!("survey failed ({why}); looking again"),
                    );
                    self.queue.push_front(Action::Look);
                    self.queue.push_front(Action::Wait { ms: self.settle_ms });
                }
            }
            (Action::CheckGrasp { cube, .. }, Outcome::Checked { verdict, board }) => {
                let in_jaws = self.checked(&cube, &verdict);
                self.fresh_board = self.check_board(&verdict, board.as_ref(), in_jaws);
            }
            (Action::Align { cube, look, .. }, Outcome::Aligned(m)) => {
                self.aligned(&cube, look, Ok(&m))
            }
            (Action::Align { cube, look, .. }, Outcome::AlignFailed(why)) => {
                self.aligned(&cube, look, Err(&why))
            }
            (Action::Finish, _) => self.state = EngineState::Finished,
            (action, outcome) => self.fault(Fault::Unanswered {
                action: Box::new(action),
                outcome: Box::new(outcome),
            }),
        }
    }

    /// Leaves the fault state: the pose comes from the bus again; the run looks again. The
    /// cube being picked or carried goes back to the queue (the jaws may have let it go): the
    /// next survey finds it again or marks it unseen.
    pub fn resume(&mut self, pose_deg: ArmJointsDeg, gripper_deg: f64) {
        if let EngineState::Faulted(_) = self.state {
            self.state = EngineState::Running;
            self.set_pose(pose_deg, gripper_deg);
            if let Some(r) = self.current.and_then(|id| self.cubes.get_mut(id))
                && matches!(r.status, CubeStatus::Picking | CubeStatus::Verified)
            {
                r.status = CubeStatus::Queued;
            }
            self.current = None;
            self.pick = None;
            self.aligning = None;
            self.look_before_next = false;
            self.queue.clear();
            self.failed_looks = 0;
            self.say(LogKind::Info, "resumed: surveying again".to_string());
            self.queue_survey();
        }
    }

    /// Something outside the engine's own actions went wrong (the bus halted while it
    /// waited): it faults as if its action had failed; [`Engine::resume`] leaves it.
    pub fn halt(&mut self, error: crate::servo::BusError) {
        if self.state == EngineState::Running {
            self.queue.clear();
            self.fault(Fault::Halted(error));
        }
    }

    /// Stops planning: the run ends where it is. A run that already finished or was aborted
    /// stays as it ended.
    pub fn abort(&mut self) {
        if matches!(self.state, EngineState::Finished | EngineState::Aborted) {
            return;
        }
        self.queue.clear();
        self.state = EngineState::Aborted;
        self.say(LogKind::Info, "run aborted by the operator".to_string());
    }

    fn looked(&mut self, survey: &Survey) {
        self.failed_looks = 0;
        self.fresh_board = false;
        self.look_before_next = false;
        self.cubes.update(&survey.sightings, self.match_radius_mm);
        self.say(
            LogKind::Info,
            format!(
                "survey: {} cube(s) seen; board {}",
                survey.sightings.len(),
                survey.registration
            ),
        );
        for h in &survey.maybe_hidden {
            self.say(LogKind::Info, format!("survey: {h}"));
        }
        match self.style {
            MotionStyle::Planned => self.plan_next_pick(),
            MotionStyle::Original => self.plan_original_round(),
        }
    }

    /// Chooses the next cube that can be picked and queues its pick, skipping the ones that
    /// cannot be reached (with the reason); finishes when none is left.
    fn plan_next_pick(&mut self) {
        loop {
            let Some(id) = self.cubes.next_queued(self.current) else {
                self.current = None;
                self.queue.push_back(Action::Finish);
                return;
            };
            let Some(record) = self.cubes.get(id) else {
                return;
            };
            let tag = record.tag();
            let sighting = record.last_seen.clone();
            let plan = self
                .planner
                .pick(&sighting, &self.queued_pose())
                .and_then(|p| {
                    self.planner
                        .place(&sighting.color, &p.lift.joints_deg)
                        .map(|place| (p, place))
                });
            match plan {
                Ok((pick, place)) => {
                    if let Some(r) = self.cubes.get_mut(id) {
                        r.status = CubeStatus::Picking;
                    }
                    self.current = Some(id);
                    self.grasp_attempts += 1;
                    if let Some(r) = self.cubes.get_mut(id) {
                        r.attempts += 1;
                    }
                    if self.visual_servo && self.style == MotionStyle::Planned {
                        let (pick, shift) = self.learned_start(&sighting, pick);
                        self.queue_align(&tag, &sighting, &pick, shift, 1);
                    } else {
                        self.queue_descent(&tag, &pick, Some(&place));
                    }
                    return;
                }
                Err(e) => {
                    if let Some(r) = self.cubes.get_mut(id) {
                        r.status = CubeStatus::Skipped(e.to_string());
                    }
                    self.say(LogKind::Skip, format!("{tag} skipped: {e}"));
                }
            }
        }
    }

    /// Above the cube (unless the arm stands there: the visual servo's last look), then down,
    /// close, lift and (with `verify_grasp`) the check at the lift pose; without the check,
    /// `place` (or one planned from the lift) follows straight on.
    fn queue_descent(&mut self, cube: &CubeTag, p: &PickPlan, place: Option<&PlacePlan>) {
        let (open, closed) = (self.open_deg, self.closed_deg);
        let c = || cube.clone();
        let above_already =
            self.aligning.take().is_some() && self.queued_pose() == p.above.joints_deg;
        if !above_already {
            self.push_move(&p.above, open, Purpose::AbovePick { cube: c() });
        }
        self.push_move(&p.grasp, open, Purpose::Descend { cube: c() });
        self.push_move(&p.grasp, closed, Purpose::CloseJaws { cube: c() });
        self.push_move(&p.lift, closed, Purpose::Lift { cube: c() });
        if self.verify_grasp {
            // Checked where the jaws lifted it: no trip back to the survey pose.
            self.queue.push_back(Action::Wait { ms: self.settle_ms });
            self.queue.push_back(Action::CheckGrasp {
                cube: c(),
                expected: GraspExpectation {
                    color: cube.color.clone(),
                    joints_deg: p.lift.joints_deg,
                    board: self.cubes.on_board(),
                },
            });
        }
        self.pick = Some(p.clone());
        if !self.verify_grasp {
            let place = match place {
                Some(place) => Ok(place.clone()),
                None => self.planner.place(&cube.color, &p.lift.joints_deg),
            };
            match place {
                Ok(place) => self.queue_place(cube, &place.above, &place.into, closed),
                Err(error) => self.fault(Fault::CannotPlace {
                    cube: cube.clone(),
                    checked: false,
                    error,
                }),
            }
        }
    }

    fn queue_place(&mut self, cube: &CubeTag, above: &Waypoint, into: &Waypoint, grip: f64) {
        let c = || cube.clone();
        self.push_move(above, grip, Purpose::AboveBin { cube: c() });
        self.push_move(into, grip, Purpose::IntoBin { cube: c() });
        self.push_move(into, self.open_deg, Purpose::OpenJaws { cube: c() });
        self.push_move(above, self.open_deg, Purpose::LeaveBin { cube: c() });
    }

    /// Out of the bin: straight on to the next cube when the grasp check's frame showed the
    /// board (fresh positions near the pick) and no grasp failed since the last look, else
    /// back to the survey pose to look (before the run ends, too).
    fn after_place(&mut self) {
        if self.style == MotionStyle::Planned
            && self.verify_grasp
            && self.fresh_board
            && !self.look_before_next
            && self.cubes.next_queued(None).is_some()
        {
            self.fresh_board = false;
            self.plan_next_pick();
        } else {
            self.queue_survey();
        }
    }

    fn queue_release_and_look(&mut self) {
        let survey = self.waypoint_at_survey();
        self.push_move(&survey, self.open_deg, Purpose::Release);
        self.queue.push_back(Action::Wait { ms: self.settle_ms });
        self.queue.push_back(Action::Look);
    }

    /// Survey pose, settle, look (the original goes there joint by joint and waits 2 s).
    fn queue_survey(&mut self) {
        match self.style {
            MotionStyle::Planned => {
                self.push_survey(self.open_deg);
                self.queue.push_back(Action::Wait { ms: self.settle_ms });
            }
            MotionStyle::Original => {
                let to = self.survey_deg;
                self.push_joint_by_joint(to, self.open_deg);
                self.queue.push_back(Action::Wait {
                    ms: ORIGINAL_AFTER_SURVEY_MS.max(self.settle_ms),
                });
            }
        }
        self.queue.push_back(Action::Look);
    }

    fn push_survey(&mut self, gripper_deg: f64) {
        let survey = self.waypoint_at_survey();
        self.push_move(&survey, gripper_deg, Purpose::Survey);
    }

    /// Where the last finished move left the arm, as a waypoint: the pick's lift when it is
    /// there (with its target and candidate), else its FK.
    fn waypoint_here(&self) -> Waypoint {
        if let Some(lift) = self
            .pick
            .as_ref()
            .map(|p| &p.lift)
            .filter(|w| w.joints_deg == self.pose_deg)
        {
            return lift.clone();
        }
        let tool = self.planner.arm().chain.tool(&self.pose_deg).position_mm;
        Waypoint {
            joints_deg: self.pose_deg,
            tool_mm: tool.into(),
            candidate: None,
            pitch_deg: 0.0,
        }
    }

    fn waypoint_at_survey(&self) -> Waypoint {
        let tool = self.planner.arm().chain.tool(&self.survey_deg).position_mm;
        Waypoint {
            joints_deg: self.survey_deg,
            tool_mm: tool.into(),
            candidate: None,
            pitch_deg: 0.0,
        }
    }

    fn push_move(&mut self, w: &Waypoint, gripper_deg: f64, purpose: Purpose) {
        self.queue.push_back(Action::Move {
            joints_deg: w.joints_deg,
            gripper_deg,
            purpose,
            tool_mm: w.tool_mm,
            candidate: w.candidate,
        });
    }

    /// The original's joint-by-joint move from where the queue leaves the arm.
    fn push_joint_by_joint(&mut self, to: ArmJointsDeg, gripper_deg: f64) {
        let mut q = self.queued_pose();
        for (j, name) in ORIGINAL_JOINT_ORDER {
            let (Some(now), Some(target)) = (q.get(j).copied(), to.get(j).copied()) else {
                continue;
            };
            if (now - target).abs() < 0.5 {
                continue;
            }
            if let Some(slot) = q.get_mut(j) {
                *slot = target;
            }
            let tool = self.planner.arm().chain.tool(&q).position_mm;
            self.queue.push_back(Action::Move {
                joints_deg: q,
                gripper_deg,
                purpose: Purpose::Joint { joint: name },
                tool_mm: tool.into(),
                candidate: None,
            });
        }
    }

    /// Where the arm will be once the queued moves are done.
    fn queued_pose(&self) -> ArmJointsDeg {
        self.queue
            .iter()
            .rev()
            .find_map(|a| match a {
                Action::Move { joints_deg, .. } => Some(*joints_deg),
                _ => None,
            })
            .unwrap_or(self.pose_deg)
    }

    /// `--motion original`: every cube of this one frame, each from the vertical home pose,
    /// joint by joint, with the original's pauses; no grasp check, no retry.
    fn plan_original_round(&mut self) {
        let ids: Vec<usize> = self
            .cubes
            .all()
            .iter()
            .filter(|r| r.status == CubeStatus::Queued)
            .map(|r| r.id)
            .collect();
        if ids.is_empty() || self.original_rounds >= self.max_attempts {
            if ids.is_empty() && self.original_rounds == 0 {
                self.queue.push_back(Action::Wait {
                    ms: ORIGINAL_NOTHING_FOUND_MS,
                });
            }
            // The cubes still seen after the last round are given up, saying why.
            let why = format!("still on the board after {} round(s)", self.original_rounds);
            for id in ids {
                if let Some(r) = self.cubes.get_mut(id) {
                    let tag = r.tag();
                    r.status = CubeStatus::Skipped(why.clone());
                    self.say(LogKind::Skip, format!("{tag} skipped: {why}"));
                }
            }
            self.queue.push_back(Action::Finish);
            return;
        }
        self.original_rounds += 1;
        for id in ids {
            let Some(record) = self.cubes.get(id) else {
                continue;
            };
            let tag = record.tag();
            let [x, y, _] = record.last_seen.top_mm;
            let pick = self
                .planner
                .reach_point([x, y, self.pick_z_mm], &self.home_deg);
            let place = self.planner.bin_point(&tag.color, &self.home_deg);
            let (Some(pick), Some(place)) = (pick, place) else {
                if let Some(r) = self.cubes.get_mut(id) {
                    r.status = CubeStatus::Skipped("out of reach or no bin".into());
                }
                self.say(
                    LogKind::Skip,
                    format!("{tag} skipped: out of reach or no bin"),
                );
                continue;
            };
            self.grasp_attempts += 1;
            if let Some(r) = self.cubes.get_mut(id) {
                r.attempts += 1;
                r.status = CubeStatus::Picking;
            }
            let (open, closed) = (self.open_deg, self.closed_deg);
            let c = || tag.clone();
            self.push_joint_by_joint(self.home_deg, open);
            self.queue.push_back(Action::Wait {
                ms: ORIGINAL_AFTER_HOME_MS,
            });
            self.push_move(&pick, open, Purpose::Descend { cube: c() });
            self.queue.push_back(Action::Wait {
                ms: ORIGINAL_AFTER_REACH_MS,
            });
            self.push_move(&pick, closed, Purpose::CloseJaws { cube: c() });
            self.queue.push_back(Action::Wait {
                ms: ORIGINAL_AFTER_JAWS_MS,
            });
            self.push_joint_by_joint(self.home_deg, closed);
            self.queue.push_back(Action::Wait {
                ms: ORIGINAL_AFTER_HOME_MS,
            });
            self.push_move(&place, closed, Purpose::IntoBin { cube: c() });
            self.queue.push_back(Action::Wait {
                ms: ORIGINAL_AFTER_REACH_MS,
            });
            self.push_move(&place, open, Purpose::OpenJaws { cube: c() });
            self.queue.push_back(Action::Wait {
                ms: ORIGINAL_AFTER_JAWS_MS,
            });
        }
        self.queue_survey();
    }

    fn fault(&mut self, fault: Fault) {
        self.say(LogKind::Fault, fault.to_string());
        self.faults.push(fault.clone());
        self.state = EngineState::Faulted(fault);
    }

    fn say(&mut self, kind: LogKind, text: String) {
        self.log.push(LogLine { kind, text });
    }
}
