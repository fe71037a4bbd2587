//! The records of a session, one JSON object a line.

use serde::{Deserialize, Serialize};

/// One cube as the pipeline reported it: a recording keeps the pipeline's own detection.
pub type RecordedDetection = crate::vision::Detection;

/// One survey frame and what the pipeline found in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    /// The PNG, relative to the session directory.
    pub frame: String,
    /// The joint angles the arm was commanded to when the frame was taken, deg.
    pub joints_deg: [f64; 5],
    /// The frame's time on the rig's clock, ms.
    pub timestamp_ms: u64,
    pub detections: Vec<RecordedDetection>,
}

/// One line on the serial link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TranscriptLine {
    /// On the link's clock, ms.
    pub t_ms: u64,
    /// "tx" (host to firmware) or "rx".
    pub dir: String,
    pub line: String,
}

/// One engine action and what carrying it out gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventRecord {
    pub step: u64,
    pub action: String,
    pub outcome: String,
}

/// Whether `today` reproduces `recorded`: the same cubes in the same order, each within
/// `pixel_tol_px` and `robot_tol_mm`.
pub fn detections_match(
    recorded: &[RecordedDetection],
    today: &[RecordedDetection],
    pixel_tol_px: f64,
    robot_tol_mm: f64,
) -> bool {
    recorded.len() == today.len()
        && recorded.iter().zip(today).all(|(a, b)| {
            let pixel = (a.pixel[0] - b.pixel[0]).hypot(a.pixel[1] - b.pixel[1]);
            let robot = match (a.robot_mm, b.robot_mm) {
                (Some(p), Some(q)) => p
                    .iter()
                    .zip(q)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
                    .sqrt(),
                (None, None) => 0.0,
                _ => f64::INFINITY,
            };
            a.color == b.color && pixel <= pixel_tol_px && robot <= robot_tol_mm
        })
}
