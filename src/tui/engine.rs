//! What the console shows of the sort engine and the detections, as plain snapshots.
//!
//! The sort engine runs on the sort thread (`console_run.rs`, `sort_thread.rs`); the console
//! only ever sees an [`EngineView`] (the thread's `SortNews::View`, as `Event::Engine`) and
//! answers the sort keys with `Effect::Engine`. Until an engine is attached (there is no
//! camera, or its vision could not start), `available` is false and the keys only log that the
//! engine is not there.

/// Where a cube is in the sort run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowStatus {
    Queued,
    Picking,
    Verified,
    Placed,
    Failed,
}

impl RowStatus {
    pub fn label(self) -> &'static str {
        match self {
            RowStatus::Queued => "queued",
            RowStatus::Picking => "picking",
            RowStatus::Verified => "verified",
            RowStatus::Placed => "placed",
            RowStatus::Failed => "failed",
        }
    }
}

/// One detected cube as the vision pipeline reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionRow {
    pub color: String,
    pub pixel: [f64; 2],
    /// Robot frame, mm; `None` when the board is not registered.
    pub robot_mm: Option<[f64; 3]>,
    pub area_px: f64,
    pub yaw_deg: f64,
    pub status: RowStatus,
}

/// A snapshot of the engine for the status line, the detections panel and the map.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EngineView {
    /// Whether an engine is attached at all.
    pub available: bool,
    /// `idle`, `running`, `paused`, `picking red #2`, ...
    pub state: String,
    /// What the next step will do.
    pub next_action: Option<String>,
    /// The next step's IK question and the candidate the engine chose, when it is a move to a
    /// Cartesian target (the IK panel shows its table).
    pub next_ik: Option<NextIk>,
    pub detections: Vec<DetectionRow>,
}

/// A move's IK question: where the tool goes and which candidate the engine took.
#[derive(Debug, Clone, PartialEq)]
pub struct NextIk {
    pub label: String,
    pub tool_mm: [f64; 3],
    pub choice: crate::sort::IkChoice,
}

impl EngineView {
    /// No engine yet: the panels say so.
    pub fn unavailable() -> EngineView {
        EngineView {
            available: false,
            state: "not available".into(),
            next_action: None,
            next_ik: None,
            detections: Vec::new(),
        }
    }
}
