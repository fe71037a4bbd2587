//! What the console's clock tick looks at besides the engine: the simulator's truth (averaged
//! over the model's joint noise, an event only when the screen would change) and the camera's
//! frame rate.

use super::event::Event;
use super::state::{App, TruthView};
use crate::kinematics::DhChain;
use crate::sim::backend::Truth;
use crate::sim::world::CubePlace;
use std::time::{Duration, Instant};

/// The truth overlay follows the simulated arm only when it moved more than this (the model's
/// joint noise must not redraw the screen five times a second), mm and deg.
const TRUTH_MOVE_MM: f64 = 2.0;
const TRUTH_TURN_DEG: f64 = 1.0;
/// Weight of a new truth sample in the running average that evens out the joint noise.
const TRUTH_SMOOTHING: f64 = 0.3;
/// A sample this far from the average is a real move: the average jumps to it, mm.
const TRUTH_JUMP_MM: f64 = 10.0;
/// The camera rate shown is counted over this long, so that it does not flicker.
const CAMERA_RATE_WINDOW: Duration = Duration::from_secs(3);

/// Counts camera frames over the last [`CAMERA_RATE_WINDOW`].
pub struct CameraRate {
    pub frames: u32,
    since: Instant,
    shown: Option<u32>,
}

impl Default for CameraRate {
    fn default() -> CameraRate {
        CameraRate {
            frames: 0,
            since: Instant::now(),
            shown: None,
        }
    }
}

/// The running average of the simulated arm's truth.
#[derive(Default)]
pub struct TruthAverage {
    joints_deg: [f64; 5],
    tool_mm: [f64; 3],
    started: bool,
}

impl TruthAverage {
    fn add(&mut self, joints_deg: [f64; 5], tool_mm: [f64; 3]) {
        let far = distance(&self.tool_mm, &tool_mm) > TRUTH_JUMP_MM;
        if !self.started || far {
            *self = TruthAverage {
                joints_deg,
                tool_mm,
                started: true,
            };
            return;
        }
        let mix = |old: &mut f64, new: f64| *old += TRUTH_SMOOTHING * (new - *old);
        for (o, n) in self.joints_deg.iter_mut().zip(joints_deg) {
            mix(o, n);
        }
        for (o, n) in self.tool_mm.iter_mut().zip(tool_mm) {
            mix(o, n);
        }
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The clock moved: look at the simulator's truth and the camera; an event only when what the
/// screen shows would change.
pub fn on_tick(
    app: &App,
    truth: Option<&Truth>,
    chain: &DhChain,
    average: &mut TruthAverage,
) -> Option<Event> {
    let scene = truth?.scene();
    let tool = scene.arm.tool_pose(chain).translation.vector;
    let cubes: Vec<(String, [f64; 2])> = scene
        .world
        .cubes
        .iter()
        .filter(|c| c.place == CubePlace::Table)
        .map(|c| {
            let t = c.pose.translation.vector;
            (c.color.clone(), [t.x, t.y])
        })
        .collect();
    average.add(scene.arm.joints_deg, [tool.x, tool.y, tool.z]);
    let view = TruthView {
        joints_deg: average.joints_deg,
        tool_mm: average.tool_mm,
        cubes,
    };
    let changed = match &app.truth {
        None => true,
        Some(old) => {
            let moved = distance(&old.tool_mm, &view.tool_mm);
            let turned = old
                .joints_deg
                .iter()
                .zip(&view.joints_deg)
                .any(|(a, b)| (a - b).abs() > TRUTH_TURN_DEG);
            let cubes_moved = old.cubes.len() != view.cubes.len()
                || old.cubes.iter().zip(&view.cubes).any(|(a, b)| {
                    a.0 != b.0 || (a.1[0] - b.1[0]).hypot(a.1[1] - b.1[1]) > TRUTH_MOVE_MM
                });
            moved > TRUTH_MOVE_MM || turned || cubes_moved
        }
    };
    changed.then_some(Event::Truth(view))
}

/// The camera's rate over the last window, when it changed.
pub fn camera_rate(has_camera: bool, rate: &mut CameraRate) -> Option<Event> {
    if !has_camera || rate.since.elapsed() < CAMERA_RATE_WINDOW {
        return None;
    }
    let per_s = (f64::from(rate.frames) / rate.since.elapsed().as_secs_f64()).round() as u32;
    rate.frames = 0;
    rate.since = Instant::now();
    if rate.shown == Some(per_s) {
        return None;
    }
    rate.shown = Some(per_s);
    Some(Event::CameraRate(Some(f64::from(per_s))))
}
