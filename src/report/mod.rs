//! The run report of a simulated sort, the run's judge: what the engine did, held against the simulator's truth
//! (where every cube really is, what the jaws really closed on and held). Only the report sees
//! the truth; the engine decided without it. Grasp attempts, first-try successes and catches of
//! the wrong colour are the jaws' own (the simulator's events), never the engine's verdicts; a
//! grasp check is right only when it names the colour the jaws truly hold (or none).
//!
//! It stands above both the sort engine and the simulator, which know nothing of it: the
//! world the engine acts in does not judge it.

mod jaws;
mod left;
mod servo;

pub use servo::{ServoLook, ServoSummary};

use crate::sim::backend::Truth;
use crate::sim::world::CubePlace;
use crate::sort::{Action, CubeRecord, CubeTag, Engine, GraspVerdict, Outcome, Purpose, Survey};
use jaws::{Aim, Jaws};
use serde::Serialize;

/// Collects the honest figures while a run goes.
#[derive(Debug)]
pub struct Audit {
    localization_errors_mm: Vec<f64>,
    verify_false_positives: u32,
    verify_false_negatives: u32,
    verify_undecided: u32,
    events_cursor: u64,
    jaws: Jaws,
    /// The engine's cube the last action that named one was for.
    aimed: Aim,
    /// Where each true cube stood when the run began, xy mm.
    start_xy: Vec<[f64; 2]>,
    servo: servo::ServoLooks,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorStats {
    pub mean: f64,
    pub max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubeResult {
    pub color: String,
    /// Closings of the jaws on it (or on empty air aimed at it).
    pub attempts: u32,
    /// sorted | misplaced | skipped | left
    pub result: &'static str,
    /// Why it is not in its bin; every cube that is not in a bin has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// The run's times, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunTimes {
    pub sim_s: f64,
    /// The firmware's own limit for the moves sent: each as one `SET`.
    pub firmware_limit_s: f64,
    pub wall_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    pub cubes_total: usize,
    pub cubes_sorted_correctly: usize,
    pub cubes_misplaced: usize,
    pub cubes_left: usize,
    /// Closings of the jaws (each a pick cycle).
    pub grasp_attempts: u32,
    /// Cubes the jaws truly held on the first closing charged to them.
    pub first_try_successes: u32,
    /// Grasp checks that named a cube the jaws do not hold (empty jaws, or a cube of another
    /// colour than the one named: "held" for the target with a wrong catch in the jaws), and
    /// checks that said "not held" with a cube in them.
    pub verify_false_positives: u32,
    pub verify_false_negatives: u32,
    /// Checks whose view could not tell (they claim nothing; the engine looks again).
    pub verify_undecided: u32,
    /// Closings that took a cube of another colour than the one aimed at.
    pub wrong_color_catches: u32,
    /// Closings aimed at a cube a missed grasp had shoved since the last survey look, and how
    /// many of them came up empty (what skipping the survey between picks could hide).
    pub closings_after_unseen_nudge: u32,
    pub misses_after_unseen_nudge: u32,
    pub localization_error_mm: ErrorStats,
    pub sim_time_s: f64,
    /// The firmware's own limit for the moves the plan sent: each as one `SET`
    /// (Σ(|Δ| + 1) · step_ms), without the splitting, settling and looking a run adds, s.
    /// A move that needed no `SET` (already there) costs nothing.
    pub firmware_limit_s: f64,
    pub wall_time_s: f64,
    /// Simulated time per grasp attempt, s (none without attempts).
    pub time_per_pick_cycle_s: Option<f64>,
    /// Simulated time per cube sorted into its bin, s (none when none was).
    pub time_per_cube_sorted_s: Option<f64>,
    pub faults: Vec<String>,
    /// Why the recording stopped (`--record`), naming the file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording_error: Option<String>,
    /// The visual servo's looks (`[sort] visual_servo`; absent when it made none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visual_servo: Option<ServoSummary>,
    pub cubes: Vec<CubeResult>,
}

impl Audit {
    /// Starts with the scene as it is before the run.
    pub fn new(truth: &Truth) -> Audit {
        let start_xy = truth
            .scene()
            .world
            .cubes
            .iter()
            .map(|c| {
                let t = c.pose.translation.vector;
                [t.x, t.y]
            })
            .collect();
        let (_, events_cursor) = truth.events_since(u64::MAX);
        Audit {
            localization_errors_mm: Vec::new(),
            verify_false_positives: 0,
            verify_false_negatives: 0,
            verify_undecided: 0,
            events_cursor,
            jaws: Jaws::default(),
            aimed: Aim::default(),
            start_xy,
            servo: servo::ServoLooks::default(),
        }
    }

    /// One action of the run and what it gave: the jaws' events while it ran (charged to the
    /// cube it was for), the survey against the true cubes, the grasp check against the jaws.
    pub fn on_step(&mut self, action: &Action, outcome: &Outcome, truth: &Truth, cube_mm: f64) {
        if let Some(tag) = aimed(action) {
            self.aimed = Aim {
                record: Some(tag.id),
                color: Some(tag.color.clone()),
            };
        }
        let (events, next) = truth.events_since(self.events_cursor);
        self.events_cursor = next;
        self.jaws.on_events(&self.aimed, &events);
        self.servo.on_step(action, outcome);
        match (action, outcome) {
            (_, Outcome::Looked(survey)) => {
                self.jaws.on_look();
                self.on_survey(survey, truth, cube_mm)
            }
            (Action::CheckGrasp { cube, .. }, Outcome::Checked { verdict, board }) => {
                self.on_verdict(cube, verdict);
                if let Some(survey) = board {
                    self.on_survey(survey, truth, cube_mm);
                }
            }
            _ => {}
        }
    }

    /// Each sighting against the nearest true cube of its colour on the table, in xy.
    fn on_survey(&mut self, survey: &Survey, truth: &Truth, cube_size_mm: f64) {
        let scene = truth.scene();
        for s in &survey.sightings {
            let nearest = scene
                .world
                .cubes
                .iter()
                .filter(|c| c.place == CubePlace::Table && c.color == s.color)
                .map(|c| {
                    let top = c.top_centre_mm(cube_size_mm);
                    (top.x - s.top_mm[0]).hypot(top.y - s.top_mm[1])
                })
                .min_by(f64::total_cmp);
            if let Some(d) = nearest {
                self.localization_errors_mm.push(d);
            }
        }
    }

    /// The check's verdict on `cube` against the colour the jaws truly hold (from the events).
    fn on_verdict(&mut self, cube: &CubeTag, verdict: &GraspVerdict) {
        if verdict.undecided {
            self.verify_undecided += 1;
            return;
        }
        let named = if verdict.held {
            Some(cube.color.as_str())
        } else {
            verdict.wrong_color.as_deref()
        };
        match (named, self.jaws.held_color()) {
            (Some(said), Some(truly)) if said == truly => {}
            (Some(_), _) => self.verify_false_positives += 1,
            (None, Some(_)) => self.verify_false_negatives += 1,
            (None, None) => {}
        }
    }

    /// The report at the end of the run. `not_started`: the fault that kept the run from
    /// starting at all (the bus could not connect).
    pub fn report(
        mut self,
        engine: &Engine,
        truth: &Truth,
        times: RunTimes,
        not_started: Option<String>,
    ) -> RunReport {
        let (events, _) = truth.events_since(self.events_cursor);
        self.jaws.on_events(&self.aimed, &events);
        let scene = truth.scene();
        let records = engine.cubes().all();
        // The true cube each of the engine's cubes stands for: the first one its closings
        // touched, else the nearest of its colour to where the engine last saw it.
        let links: std::collections::HashMap<usize, usize> = records
            .iter()
            .filter_map(|r| {
                let cube = self
                    .jaws
                    .touched_for(r.id)
                    .or_else(|| self.nearest(r, &scene));
                cube.map(|c| (r.id, c))
            })
            .collect();
        let link = |id: usize| links.get(&id).copied();
        let stop = left::Stop::of(engine.state(), not_started.is_some());
        let mut faults: Vec<String> = engine.faults.iter().map(ToString::to_string).collect();
        faults.extend(not_started);
        let cubes: Vec<CubeResult> = scene
            .world
            .cubes
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let tally = self.jaws.tally(i, &link);
                let mine: Vec<&CubeRecord> =
                    records.iter().filter(|r| link(r.id) == Some(i)).collect();
                let gave_up = mine.iter().find_map(|r| r.gave_up_reason());
                let result = match &c.place {
                    CubePlace::Bin { correct: true, .. } => "sorted",
                    CubePlace::Bin { correct: false, .. } => "misplaced",
                    CubePlace::Table if gave_up.is_some() => "skipped",
                    _ => "left",
                };
                let reason = match c.place {
                    CubePlace::Bin { .. } => None,
                    _ => Some(left::reason(&left::Left {
                        held: c.place == CubePlace::Held,
                        gave_up,
                        stop,
                        dropped: self.jaws.dropped_on_table(i),
                        records: &mine,
                        attempts: tally.attempts,
                    })),
                };
                CubeResult {
                    color: c.color.clone(),
                    attempts: tally.attempts,
                    result,
                    reason,
                }
            })
            .collect();
        let first_try_successes = (0..scene.world.cubes.len())
            .filter(|&i| self.jaws.tally(i, &link).first_try)
            .count() as u32;
        let count = |r: &str| cubes.iter().filter(|c| c.result == r).count();
        let errors = &self.localization_errors_mm;
        let mean = if errors.is_empty() {
            0.0
        } else {
            errors.iter().sum::<f64>() / errors.len() as f64
        };
        let grasp_attempts = self.jaws.closings().len() as u32;
        let unseen = |missed: bool| {
            self.jaws
                .closings()
                .iter()
                .filter(|c| c.after_unseen_nudge && (!missed || !c.grasped))
                .count() as u32
        };
        let sorted = count("sorted");
        let per = |n: usize| (n > 0).then(|| times.sim_s / n as f64);
        RunReport {
            cubes_total: cubes.len(),
            cubes_sorted_correctly: sorted,
            cubes_misplaced: count("misplaced"),
            cubes_left: count("left") + count("skipped"),
            grasp_attempts,
            first_try_successes,
            verify_false_positives: self.verify_false_positives,
            verify_false_negatives: self.verify_false_negatives,
            verify_undecided: self.verify_undecided,
            wrong_color_catches: self.jaws.wrong_color_catches(),
            closings_after_unseen_nudge: unseen(false),
            misses_after_unseen_nudge: unseen(true),
            localization_error_mm: ErrorStats {
                mean,
                max: errors.iter().copied().fold(0.0, f64::max),
            },
            sim_time_s: times.sim_s,
            firmware_limit_s: times.firmware_limit_s,
            wall_time_s: times.wall_s,
            time_per_pick_cycle_s: per(grasp_attempts as usize),
            time_per_cube_sorted_s: per(sorted),
            faults,
            recording_error: None,
            visual_servo: self.servo.summary(),
            cubes,
        }
    }

    /// The true cube of `record`'s colour nearest to where the engine last saw it: on the
    /// table where it is now, or where it stood at the start.
    fn nearest(&self, record: &CubeRecord, scene: &crate::sim::camera::SimScene) -> Option<usize> {
        let [x, y, _] = record.last_seen.top_mm;
        let distance = |i: usize, c: &crate::sim::world::Cube| {
            let t = c.pose.translation.vector;
            let now = (c.place == CubePlace::Table).then(|| (t.x - x).hypot(t.y - y));
            let start = self.start_xy.get(i).map(|s| (s[0] - x).hypot(s[1] - y));
            now.into_iter().chain(start).fold(f64::INFINITY, f64::min)
        };
        scene
            .world
            .cubes
            .iter()
            .enumerate()
            .filter(|(_, c)| c.color == record.last_seen.color)
            .map(|(i, c)| (i, distance(i, c)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }
}

/// The engine's cube an action is for, if it names one.
fn aimed(action: &Action) -> Option<&CubeTag> {
    match action {
        Action::CheckGrasp { cube, .. } | Action::Align { cube, .. } => Some(cube),
        Action::Move { purpose, .. } => match purpose {
            Purpose::AbovePick { cube }
            | Purpose::Descend { cube }
            | Purpose::CloseJaws { cube }
            | Purpose::Lift { cube }
            | Purpose::Relax { cube }
            | Purpose::AboveBin { cube }
            | Purpose::IntoBin { cube }
            | Purpose::OpenJaws { cube }
            | Purpose::LeaveBin { cube }
            | Purpose::PutBack { cube } => Some(cube),
            Purpose::Survey | Purpose::Release | Purpose::Joint { .. } => None,
        },
        Action::Wait { .. } | Action::Look | Action::Finish => None,
    }
}
