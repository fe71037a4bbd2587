//! The calibration's steps as a state machine, without I/O: it says what to do next (move to
//! a view, wait, look), takes what came of it, and keeps the views measured so far. The CLI
//! (`cli/calibrate_arm.rs`) carries its actions out on a rig in a loop; the console's sort
//! thread (`tui/calibration_run.rs`) through the bus thread, one step or a run at a time. Both
//! run this same code, as the sort engine's `Action`/`Outcome` design does.
//!
//! The order: the survey pose (its whole-board registration seeds the tracking), then each
//! view chosen with the fit so far (approached from alternate sides, settled, a few frames
//! registered), the last `held_out_views` kept out of the fit, and back to the survey pose.

use super::model::{ArmModelFixed, ArmParams, JawPoint, Param, View};
use super::outcome::Measured;
use super::setup::{nominal, nominal_params, params_to_estimate, view_settings};
use super::solve::{FitSettings, fit};
use super::views::{ViewSettings, next_view};
use crate::config::Config;
use crate::joint::{ArmJointsDeg, Joint};
use crate::servo::{Gate, ServoDeg, Target};
use nalgebra::{Isometry3, Point3};

/// What to do next.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Move here (jaws open) through the gate; answer [`Reply::Moved`] with the pose read back.
    Move(Target),
    /// Let this much of the rig's time pass with the arm standing, ms; answer [`Reply::Waited`].
    Wait(u64),
    /// Take a frame and register the board in it; answer [`Reply::Registered`] or
    /// [`Reply::NotRegistered`].
    Look(Look),
}

/// How a frame is registered.
#[derive(Debug, Clone, PartialEq)]
pub enum Look {
    /// At the survey pose: the whole-board finder, then (a board partly out of view) the
    /// tracked registration from FK with its base sweep.
    Survey { joints_deg: ArmJointsDeg },
    /// At a view: the tracked registration seeded with `prior` (board -> camera).
    View {
        joints_deg: ArmJointsDeg,
        prior: Isometry3<f64>,
    },
}

/// What came of an action.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// The move ended; the firmware's servo angles, per channel.
    Moved(ServoDeg),
    Waited,
    /// The board's pose in the frame, the corners it rests on and their RMS, px, and the
    /// jaw fingers' outline points when they were measured.
    Registered {
        pose: Isometry3<f64>,
        corners: usize,
        rms_px: f64,
        jaws: Vec<JawPoint>,
    },
    /// No pose: why.
    NotRegistered(String),
}

/// Why a calibration ended without its measurements.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Failure {
    #[error("the board was not found at the survey pose: {0}; clear the board and check the view")]
    SurveyNotFound(String),
}

/// One view as it went, for the console's panel.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewRecord {
    /// 0: the survey pose; then the views in the order visited.
    pub index: usize,
    pub joints_deg: ArmJointsDeg,
    /// Kept out of the fit, to check it.
    pub held_out: bool,
    /// Frames registered so far, the fewest corners among them and their mean RMS, px.
    pub frames: usize,
    pub corners: Option<usize>,
    pub rms_px: Option<f64>,
    /// Why the view is not used (a frame not registered).
    pub missed: Option<String>,
    /// The offsets q1..q4 and the residual (px RMS) fitted with this view, when it was fitted.
    pub fit_after: Option<([f64; 4], f64)>,
}

/// Where the arm stands: the servo angles of q1..q5 read back after the last move, and how
/// each last moved (+1 up, -1 down, 0 not yet).
#[derive(Debug, Clone, Copy, Default)]
struct Stance {
    servo_deg: [f64; 5],
    approach: [f64; 5],
}

/// Where the session is.
#[derive(Debug, Clone, PartialEq)]
enum Phase {
    SurveyMove,
    SurveySettle,
    SurveyLook,
    /// The view's first move, past it on its approach side.
    Overshoot(ArmJointsDeg),
    ViewMove,
    ViewSettle,
    /// The pause before frame `n` (> 0) of the view.
    FrameGap,
    ViewLook,
    Return,
    Done,
    Failed(Failure),
}

/// The view being measured.
#[derive(Debug, Clone)]
struct Visit {
    joints_deg: ArmJointsDeg,
    held: bool,
    /// The prior of its first frame: the last measured pose moved as the model says.
    moved: Option<Isometry3<f64>>,
    got: Vec<View>,
    miss: Option<String>,
    frame: u32,
    rms_sum: f64,
    /// Approached from past it (two moves).
    overshoots: bool,
}

pub struct Session {
    config: Config,
    gate: Gate,
    model: ArmModelFixed,
    start: ArmParams,
    params: Vec<Param>,
    outline: [Point3<f64>; 4],
    settings: ViewSettings,
    fit_settings: FitSettings,
    survey: ArmJointsDeg,
    phase: Phase,
    at: Stance,
    last: Option<View>,
    current: ArmParams,
    views_fitted: u32,
    views_held: u32,
    fitted: Vec<View>,
    held_out: Vec<View>,
    missed: Vec<(ArmJointsDeg, String)>,
    taken: Vec<ArmJointsDeg>,
    /// Views tried so far (the approach side alternates with it).
    tried: u32,
    visit: Option<Visit>,
    records: Vec<ViewRecord>,
}

impl Session {
    /// A calibration with `config`'s model and `[calibration]`, the arm standing at `pose`
    /// (servo angles per channel, when known).
    pub fn new(config: &Config, pose: Option<&ServoDeg>) -> Session {
        let gate = Gate::from_config(config);
        let mut at = Stance::default();
        if let Some(pose) = pose {
            let map = gate.map();
            at.servo_deg = Joint::ARM.map(|j| f64::from(map.channel(j).of(pose)));
        }
        let c = &config.calibration;
        let start = nominal_params(config);
        let survey = config.poses.survey_deg;
        Session {
            model: nominal(config),
            current: start.clone(),
            start,
            params: params_to_estimate(config),
            outline: crate::workspace::BoardGeometry::from_config(&config.board)
                .outline(config.vision.board_margin_mm),
            settings: view_settings(config),
            // The running fit only steers the next view: the prior keeps a few views from
            // sending it off the board; the reported fit (`outcome`) stands on the views alone.
            fit_settings: FitSettings {
                max_iterations: c.max_iterations as usize,
                min_singular_ratio: c.min_singular_ratio,
                prior: Some(c.steer_prior.clone()),
                noise: None,
                tolerance: None,
            },
            survey,
            phase: Phase::SurveyMove,
            at,
            last: None,
            views_fitted: 0,
            views_held: 0,
            fitted: Vec::new(),
            held_out: Vec::new(),
            missed: Vec::new(),
            taken: vec![survey],
            tried: 0,
            visit: None,
            records: Vec::new(),
            gate,
            config: config.clone(),
        }
    }

    /// Views in all: the fitted ones (the survey pose the first of them) and the held-out
    /// ones.
    pub fn total_views(&self) -> usize {
        let c = &self.config.calibration;
        (c.views + c.held_out_views) as usize
    }

    /// The views so far, the one being measured last.
    pub fn records(&self) -> &[ViewRecord] {
        &self.records
    }

    /// The parameters as fitted so far.
    pub fn current(&self) -> &ArmParams {
        &self.current
    }

    pub fn finished(&self) -> bool {
        self.phase == Phase::Done
    }

    pub fn failure(&self) -> Option<&Failure> {
        match &self.phase {
            Phase::Failed(f) => Some(f),
            _ => None,
        }
    }

    /// Whether the next action starts a new view (or the return): a step ends here.
    pub fn between_views(&self) -> bool {
        match self.phase {
            Phase::SurveyMove
            | Phase::Overshoot(_)
            | Phase::Return
            | Phase::Done
            | Phase::Failed(_) => true,
            // The second move of a view approached from past it is not a boundary.
            Phase::ViewMove => !self.visit.as_ref().is_some_and(|v| v.overshoots),
            _ => false,
        }
    }

    /// The action to carry out now; `None` once finished or failed.
    pub fn next(&self) -> Option<Action> {
        let open = Some(self.config.gripper.open_deg);
        let to = |q: ArmJointsDeg| {
            Action::Move(Target {
                joints_deg: q,
                gripper_deg: open,
            })
        };
        let c = &self.config.calibration;
        Some(match &self.phase {
            Phase::SurveyMove | Phase::Return => to(self.survey),
            Phase::SurveySettle | Phase::ViewSettle => Action::Wait(c.settle_ms),
            Phase::SurveyLook => Action::Look(Look::Survey {
                joints_deg: self.survey,
            }),
            Phase::Overshoot(first) => to(*first),
            Phase::ViewMove => to(self.visit.as_ref()?.joints_deg),
            Phase::FrameGap => Action::Wait(c.frame_gap_ms),
            Phase::ViewLook => {
                let v = self.visit.as_ref()?;
                let prior = v
                    .got
                    .first()
                    .map(|g| g.board_in_camera)
                    .or(v.moved)
                    .unwrap_or_else(Isometry3::identity);
                Action::Look(Look::View {
                    joints_deg: v.joints_deg,
                    prior,
                })
            }
            Phase::Done | Phase::Failed(_) => return None,
        })
    }

    /// What came of the action [`Session::next`] gave. A reply that does not fit it is
    /// ignored.
    pub fn feed(&mut self, reply: Reply) {
        match (self.phase.clone(), reply) {
            (Phase::SurveyMove, Reply::Moved(pose)) => {
                self.moved(&pose);
                self.records.push(ViewRecord {
                    index: 0,
                    joints_deg: self.survey,
                    held_out: false,
                    frames: 0,
                    corners: None,
                    rms_px: None,
                    missed: None,
                    fit_after: None,
                });
                self.phase = Phase::SurveySettle;
            }
            (Phase::SurveySettle, Reply::Waited) => self.phase = Phase::SurveyLook,
            (
                Phase::SurveyLook,
                Reply::Registered {
                    pose,
                    corners,
                    rms_px,
                    jaws,
                },
            ) => {
                let view = View {
                    servo_deg: self.at.servo_deg,
                    approach: self.at.approach,
                    board_in_camera: pose,
                    jaws,
                };
                // The survey view counts as the first fitted view.
                self.views_fitted = 1;
                self.fitted = vec![view.clone()];
                self.last = Some(view);
                if let Some(r) = self.records.last_mut() {
                    r.frames = 1;
                    r.corners = Some(corners);
                    r.rms_px = Some(rms_px);
                }
                self.next_visit();
            }
            (Phase::SurveyLook, Reply::NotRegistered(why)) => {
                self.phase = Phase::Failed(Failure::SurveyNotFound(why));
            }
            (Phase::Overshoot(_), Reply::Moved(pose)) => {
                self.moved(&pose);
                self.phase = Phase::ViewMove;
            }
            (Phase::ViewMove, Reply::Moved(pose)) => {
                self.moved(&pose);
                self.phase = Phase::ViewSettle;
            }
            (Phase::ViewSettle, Reply::Waited) => {
                let moved = self.prior();
                if let Some(v) = self.visit.as_mut() {
                    v.moved = Some(moved);
                }
                self.phase = Phase::ViewLook;
            }
            (Phase::FrameGap, Reply::Waited) => self.phase = Phase::ViewLook,
            (Phase::ViewLook, reply) => self.looked(reply),
            (Phase::Return, Reply::Moved(pose)) => {
                self.moved(&pose);
                self.phase = Phase::Done;
            }
            _ => {}
        }
    }

    /// The measurements, once finished; `arm_time_s` is the rig's time they took.
    pub fn measured(&self, arm_time_s: f64) -> Measured {
        Measured {
            views_fitted: self.views_fitted,
            views_held: self.views_held,
            fitted: self.fitted.clone(),
            held_out: self.held_out.clone(),
            missed: self.missed.clone(),
            arm_time_s,
        }
    }

    /// The arm stands where `pose` says: the stance and how each joint came there.
    fn moved(&mut self, pose: &ServoDeg) {
        let map = self.gate.map();
        let servo_deg = Joint::ARM.map(|j| f64::from(map.channel(j).of(pose)));
        let mut approach = self.at.approach;
        for ((a, now), was) in approach.iter_mut().zip(servo_deg).zip(self.at.servo_deg) {
            if now != was {
                *a = (now - was).signum();
            }
        }
        self.at = Stance {
            servo_deg,
            approach,
        };
    }

    /// The prior of a view's first frame: the last measured pose moved as the model says
    /// the camera moved.
    fn prior(&self) -> Isometry3<f64> {
        let Some(last) = &self.last else {
            return Isometry3::identity();
        };
        self.model
            .board_in_camera(&self.current, &self.at.servo_deg, &self.at.approach)
            * self
                .model
                .board_in_camera(&self.current, &last.servo_deg, &last.approach)
                .inverse()
            * last.board_in_camera
    }

    /// A frame of the view was registered or not: the next frame, or the view is done.
    fn looked(&mut self, reply: Reply) {
        let c = &self.config.calibration;
        let (min_corners, frames) = (c.min_view_corners as usize, c.frames_per_view.max(1));
        let at = self.at;
        let Some(v) = self.visit.as_mut() else {
            return;
        };
        match reply {
            Reply::Registered {
                pose,
                corners,
                rms_px,
                jaws,
            } if corners >= min_corners => {
                v.got.push(View {
                    servo_deg: at.servo_deg,
                    approach: at.approach,
                    board_in_camera: pose,
                    jaws,
                });
                v.rms_sum += rms_px;
                if let Some(r) = self.records.last_mut() {
                    r.frames = v.got.len();
                    r.corners = Some(r.corners.map_or(corners, |k| k.min(corners)));
                    r.rms_px = Some(v.rms_sum / v.got.len() as f64);
                }
            }
            Reply::Registered { corners, .. } => {
                v.miss = Some(format!(
                    "only {corners} board corners registered (calibration.min_view_corners = {min_corners})"
                ));
            }
            Reply::NotRegistered(why) => v.miss = Some(why),
            Reply::Moved(_) | Reply::Waited => return,
        }
        v.frame += 1;
        if v.frame < frames {
            self.phase = Phase::FrameGap;
            return;
        }
        let Some(v) = self.visit.take() else {
            return;
        };
        let record = self.records.last_mut();
        match (v.got.first().cloned(), v.miss) {
            (Some(first), None) => {
                self.last = Some(first);
                if v.held {
                    self.views_held += 1;
                    self.held_out.extend(v.got);
                } else {
                    self.views_fitted += 1;
                    self.fitted.extend(v.got);
                    let f = fit(
                        &self.model,
                        &self.start,
                        &self.params,
                        &self.fitted,
                        &self.fit_settings,
                    );
                    if let Some(r) = record {
                        let [b, s, e, w, _] = f.params.offset_deg;
                        r.fit_after = Some(([b, s, e, w], f.rms_after_px));
                    }
                    self.current = f.params;
                }
            }
            (_, why) => {
                let why = why.unwrap_or_default();
                if let Some(r) = record {
                    r.missed = Some(why.clone());
                }
                self.missed.push((v.joints_deg, why));
            }
        }
        self.tried += 1;
        self.next_visit();
    }

    /// Chooses the next view with the fit so far (so that the board stays in view however
    /// far the arm is off its model), or turns back to the survey pose.
    fn next_visit(&mut self) {
        let c = &self.config.calibration;
        let wanted = c.views + c.held_out_views;
        if self.tried >= 2 * wanted || self.views_fitted + self.views_held >= wanted {
            self.phase = Phase::Return;
            return;
        }
        let map = self.gate.map().clone();
        let servo_arr = |q: &ArmJointsDeg| map.whole_servo_deg(q);
        // A view with the whole board and its paper in view registers best; when the fit so
        // far leaves none (a bent bracket or a long camera), one that shows the corners the
        // fit compares will do.
        let choose = |outline: &[Point3<f64>]| {
            next_view(
                &self.model,
                &self.current,
                &self.params,
                &self.survey,
                &self.taken,
                outline,
                &self.settings,
                &servo_arr,
            )
        };
        let Some(joints_deg) = choose(&self.outline).or_else(|| choose(&self.model.board_points))
        else {
            self.phase = Phase::Return;
            return;
        };
        self.taken.push(joints_deg);
        let held = self.views_fitted >= c.views;
        let side = if self.tried.is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        self.records.push(ViewRecord {
            index: self.records.len(),
            joints_deg,
            held_out: held,
            frames: 0,
            corners: None,
            rms_px: None,
            missed: None,
            fit_after: None,
        });
        // Past a soft limit: straight in instead.
        let overshoot = c.approach_overshoot_deg;
        let mut first = joints_deg;
        for v in first.iter_mut().take(4) {
            *v -= side * overshoot;
        }
        let target = Target {
            joints_deg: first,
            gripper_deg: Some(self.config.gripper.open_deg),
        };
        let overshoots = overshoot > 0.0 && self.gate.check_target(&target).is_ok();
        self.visit = Some(Visit {
            joints_deg,
            held,
            moved: None,
            got: Vec::new(),
            miss: None,
            frame: 0,
            rms_sum: 0.0,
            overshoots,
        });
        self.phase = if overshoots {
            Phase::Overshoot(first)
        } else {
            Phase::ViewMove
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::ServoMap;

    /// The firmware's servo angles (whole degrees, per channel) for a target.
    fn servo_pose(config: &Config, target: &Target) -> ServoDeg {
        let map = ServoMap::from_config(config);
        let mut pose = [0; 6];
        for (j, q) in Joint::ARM.into_iter().zip(target.joints_deg) {
            if let Some(slot) = pose.get_mut(usize::from(config.joints.get(j).channel)) {
                *slot = map.servo_from_joint(j, q).round() as i32;
            }
        }
        pose
    }

    /// Runs a session on perfect eyes: every look sees the board where the arm with `truth`
    /// puts it. Returns the session and the step boundaries it passed.
    fn run(config: &Config, truth: &ArmParams) -> (Session, usize) {
        let mut s = Session::new(config, None);
        let model = nominal(config);
        let mut boundaries = 0;
        let mut actions = 0;
        while let Some(action) = s.next() {
            actions += 1;
            assert!(actions < 500, "it ends");
            if s.between_views() {
                boundaries += 1;
            }
            let reply = match action {
                Action::Move(target) => Reply::Moved(servo_pose(config, &target)),
                Action::Wait(_) => Reply::Waited,
                Action::Look(_) => Reply::Registered {
                    pose: model.board_in_camera(truth, &s.at.servo_deg, &s.at.approach),
                    corners: 54,
                    rms_px: 0.1,
                    jaws: Vec::new(),
                },
            };
            s.feed(reply);
        }
        (s, boundaries)
    }

    #[test]
    fn on_perfect_eyes_it_visits_every_view_and_its_fit_finds_the_bias() {
        let config = crate::config::shipped();
        let mut truth = nominal_params(&config);
        truth.offset_deg = [4.0, -3.0, 2.5, -5.0, 0.0];
        let (s, boundaries) = run(&config, &truth);
        assert!(s.finished() && s.failure().is_none());
        // The survey and 11 more views, the return: a step boundary each.
        assert_eq!(s.records().len(), 12);
        assert_eq!(boundaries, 13);
        let m = s.measured(1.0);
        assert_eq!((m.views_fitted, m.views_held), (10, 2));
        // The survey's one frame and three at each further view.
        assert_eq!(m.fitted.len(), 1 + 9 * 3);
        let fit = s.records().iter().rev().find_map(|r| r.fit_after).unwrap();
        for (got, want) in fit.0.iter().zip(truth.offset_deg) {
            assert!((got - want).abs() < 0.05, "{fit:?}");
        }
        assert!(
            s.records()
                .iter()
                .skip(11)
                .all(|r| r.held_out && r.fit_after.is_none())
        );
    }

    #[test]
    fn a_reply_that_does_not_fit_is_ignored_and_a_survey_miss_fails_it() {
        let config = crate::config::shipped();
        let mut s = Session::new(&config, None);
        let first = s.next();
        s.feed(Reply::Waited);
        assert_eq!(s.next(), first, "still the survey move");
        let Some(Action::Move(t)) = first else {
            panic!("{first:?}")
        };
        s.feed(Reply::Moved(servo_pose(&config, &t)));
        assert_eq!(s.next(), Some(Action::Wait(config.calibration.settle_ms)));
        assert!(!s.between_views());
        s.feed(Reply::Waited);
        assert!(matches!(s.next(), Some(Action::Look(Look::Survey { .. }))));
        s.feed(Reply::NotRegistered("no board".into()));
        assert_eq!(s.next(), None);
        assert!(s.failure().is_some_and(|f| {
            f.to_string()
                .contains("not found at the survey pose: no board")
        }));
    }
}
