//! The run report of a simulated sort: what the engine did, held against the simulator's truth
//! (where every cube really is, whether the jaws really hold one). Only the report sees the
//! truth; the engine decided without it.

use super::backend::{RigEvent, Truth};
use super::world::CubePlace;
use crate::sort::{CubeRecord, CubeStatus, Engine, EngineState, GraspVerdict, Survey};
use serde::Serialize;

/// Collects the honest figures while a run goes.
#[derive(Debug, Default)]
pub struct Audit {
    localization_errors_mm: Vec<f64>,
    verify_false_positives: u32,
    verify_false_negatives: u32,
    events_cursor: u64,
    /// Closing attempts per true cube (grasped or missed).
    attempts: Vec<u32>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorStats {
    pub mean: f64,
    pub max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubeResult {
    pub color: String,
    pub attempts: u32,
    /// sorted | misplaced | skipped | left
    pub result: &'static str,
    /// Why the engine gave up on it (its record nearest to where the cube stands).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    pub cubes_total: usize,
    pub cubes_sorted_correctly: usize,
    pub cubes_misplaced: usize,
    pub cubes_left: usize,
    pub grasp_attempts: u32,
    pub first_try_successes: u32,
    pub verify_false_positives: u32,
    pub verify_false_negatives: u32,
    pub localization_error_mm: ErrorStats,
    pub sim_time_s: f64,
    /// The firmware's own limit for the moves the plan made: each as one `SET`
    /// (Σ(|Δ| + 1) · step_ms), without the splitting, settling and looking a run adds, s.
    pub firmware_limit_s: f64,
    pub wall_time_s: f64,
    pub faults: Vec<String>,
    pub cubes: Vec<CubeResult>,
}

impl Audit {
    /// Each sighting against the nearest true cube of its colour on the table, in xy.
    pub fn on_survey(&mut self, survey: &Survey, truth: &Truth, cube_size_mm: f64) {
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

    /// The check's verdict against whether the jaws really hold a cube.
    pub fn on_grasp_check(&mut self, verdict: &GraspVerdict, truth: &Truth) {
        let held = truth.scene().world.held().is_some();
        match (verdict.held, held) {
            (true, false) => self.verify_false_positives += 1,
            (false, true) => self.verify_false_negatives += 1,
            _ => {}
        }
    }

    /// Counts the jaws' closings on each true cube since the last call.
    pub fn on_events(&mut self, truth: &Truth) {
        let (events, next) = truth.events_since(self.events_cursor);
        self.events_cursor = next;
        for e in events {
            let cube = match e {
                RigEvent::Grasped { cube, .. } => Some(cube),
                RigEvent::Missed { cube, .. } => cube,
                _ => None,
            };
            if let Some(i) = cube {
                if self.attempts.len() <= i {
                    self.attempts.resize(i + 1, 0);
                }
                if let Some(a) = self.attempts.get_mut(i) {
                    *a += 1;
                }
            }
        }
    }

    /// The report at the end of the run.
    pub fn report(
        mut self,
        engine: &Engine,
        truth: &Truth,
        sim_time_s: f64,
        firmware_limit_s: f64,
        wall_time_s: f64,
    ) -> RunReport {
        self.on_events(truth);
        let scene = truth.scene();
        let gave_up = engine
            .cubes()
            .all()
            .iter()
            .any(|r| matches!(r.status, CubeStatus::Skipped(_) | CubeStatus::Failed));
        let cubes: Vec<CubeResult> = scene
            .world
            .cubes
            .iter()
            .enumerate()
            .map(|(i, c)| CubeResult {
                color: c.color.clone(),
                attempts: self.attempts.get(i).copied().unwrap_or(0),
                result: match &c.place {
                    CubePlace::Bin { correct: true, .. } => "sorted",
                    CubePlace::Bin { correct: false, .. } => "misplaced",
                    // A cube still out there after the engine gave up on some was skipped.
                    CubePlace::Table if gave_up && *engine.state() == EngineState::Finished => {
                        "skipped"
                    }
                    _ => "left",
                },
                reason: match c.place {
                    CubePlace::Table => {
                        let t = c.pose.translation.vector;
                        gave_up_reason(engine, &c.color, [t.x, t.y])
                    }
                    _ => None,
                },
            })
            .collect();
        let count = |r: &str| cubes.iter().filter(|c| c.result == r).count();
        let errors = &self.localization_errors_mm;
        let mean = if errors.is_empty() {
            0.0
        } else {
            errors.iter().sum::<f64>() / errors.len() as f64
        };
        RunReport {
            cubes_total: cubes.len(),
            cubes_sorted_correctly: count("sorted"),
            cubes_misplaced: count("misplaced"),
            cubes_left: count("left") + count("skipped"),
            grasp_attempts: engine.grasp_attempts,
            first_try_successes: engine.first_try_successes,
            verify_false_positives: self.verify_false_positives,
            verify_false_negatives: self.verify_false_negatives,
            localization_error_mm: ErrorStats {
                mean,
                max: errors.iter().copied().fold(0.0, f64::max),
            },
            sim_time_s,
            firmware_limit_s,
            wall_time_s,
            faults: engine.faults.clone(),
            cubes,
        }
    }
}

/// The reason the engine gave up on the cube of `color` whose last sighting is nearest to
/// `at_mm` (xy), if it gave up on one.
fn gave_up_reason(engine: &Engine, color: &str, at_mm: [f64; 2]) -> Option<String> {
    let distance = |p: [f64; 3]| (p[0] - at_mm[0]).hypot(p[1] - at_mm[1]);
    engine
        .cubes()
        .all()
        .iter()
        .filter(|r| r.last_seen.color == color)
        .min_by(|a, b| distance(a.last_seen.top_mm).total_cmp(&distance(b.last_seen.top_mm)))
        .and_then(CubeRecord::gave_up_reason)
}
