//! The visual servo's looks in the run report: every look at the approach point with what it
//! measured, and per grasp how many looks it took and how far off the last one found the cube.

use crate::sort::{Action, Outcome};
use serde::Serialize;

/// One look at the approach point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServoLook {
    /// The engine's cube ("red cube #2").
    pub cube: String,
    /// 1 for a grasp's first look.
    pub look: u32,
    /// The cube's offset from the jaws, robot x, y and z, mm (none: not measured).
    pub shift_mm: Option<[f64; 3]>,
    /// What was measured, or why nothing was.
    pub detail: String,
}

/// The visual servo over the run (`[sort] visual_servo = true`; absent when it made no look).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServoSummary {
    /// Grasps that began with a look, and the looks taken.
    pub grasps: usize,
    pub looks: usize,
    pub mean_looks_per_grasp: f64,
    /// The offset the last look of each grasp measured (the one it descended on), mm.
    pub last_offset_mm: super::ErrorStats,
    pub unmeasured_looks: usize,
    pub log: Vec<ServoLook>,
}

/// The looks of a run, as they come.
#[derive(Debug, Default)]
pub struct ServoLooks {
    looks: Vec<ServoLook>,
}

impl ServoLooks {
    pub fn on_step(&mut self, action: &Action, outcome: &Outcome) {
        let Action::Align { cube, look, .. } = action else {
            return;
        };
        let (shift_mm, detail) = match outcome {
            Outcome::Aligned(m) => (Some(m.shift_mm), m.detail.clone()),
            other => (None, other.to_string()),
        };
        self.looks.push(ServoLook {
            cube: cube.to_string(),
            look: *look,
            shift_mm,
            detail,
        });
    }

    pub fn summary(self) -> Option<ServoSummary> {
        if self.looks.is_empty() {
            return None;
        }
        let grasps = self.looks.iter().filter(|l| l.look == 1).count();
        // A grasp's last look is the one before the next grasp's first (or the run's end).
        let last: Vec<f64> = self
            .looks
            .iter()
            .enumerate()
            .filter(|(i, _)| self.looks.get(i + 1).is_none_or(|n| n.look == 1))
            .filter_map(|(_, l)| l.shift_mm.map(|[x, y, z]| x.hypot(y).hypot(z)))
            .collect();
        let mean = if last.is_empty() {
            0.0
        } else {
            last.iter().sum::<f64>() / last.len() as f64
        };
        Some(ServoSummary {
            grasps,
            looks: self.looks.len(),
            mean_looks_per_grasp: self.looks.len() as f64 / grasps.max(1) as f64,
            last_offset_mm: super::ErrorStats {
                mean,
                max: last.iter().copied().fold(0.0, f64::max),
            },
            unmeasured_looks: self.looks.iter().filter(|l| l.shift_mm.is_none()).count(),
            log: self.looks,
        })
    }
}
