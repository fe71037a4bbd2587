//! Live detections: while no sort run looks, the camera's frames are run through a vision
//! pipeline of their own (so the run's board tracking is never disturbed) at
//! `console.live_detect_hz`, so that an operator jogging over the board sees the cubes the
//! camera sees now. Only frames taken while the arm stands are used: a frame from a moving
//! arm has no joint angles to place its cubes with.

use crate::camera::Frame;
use crate::config::Config;
use crate::servo::{BusEvent, ServoMap};
use crate::vision::{VisionError, VisionPipeline};

/// One cube the camera sees now.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveRow {
    pub color: String,
    pub pixel: [f64; 2],
    /// Robot frame, mm; `None` without a board pose.
    pub robot_mm: Option<[f64; 3]>,
    pub area_px: f64,
    pub yaw_deg: f64,
}

/// What one frame showed.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveDetections {
    pub rows: Vec<LiveRow>,
    /// How the board pose was found: from this frame (`chessboard`, `aruco`, `tracked`), or
    /// not (`fallback`: an earlier frame's pose; `none`).
    pub pose_source: String,
    /// Whether the board pose came from this frame.
    pub pose_from_frame: bool,
    /// The camera's timestamp of the frame, rig clock ms.
    pub frame_ms: u64,
}

pub struct LiveDetector {
    pipeline: VisionPipeline,
    map: ServoMap,
    period_ms: u64,
    last_ms: Option<u64>,
    /// Joint angles while the arm stands; `None` while it moves or the pose is unknown.
    standing: Option<[f64; 5]>,
    /// Rig clock time the arm came to rest; frames from before it are blurred by the motion.
    rested_ms: u64,
    /// The board pose the last detected frame registered itself (for the tuning gauge).
    board_pose: Option<crate::vision::geometry::BoardPose>,
}

impl LiveDetector {
    /// `None` when `console.live_detect_hz` is 0.
    pub fn new(config: &Config) -> Result<Option<LiveDetector>, VisionError> {
        let hz = config.console.live_detect_hz;
        if hz == 0 {
            return Ok(None);
        }
        // Live frames come a couple of times a second on the sort thread, often with no
        // board in view (the arm jogged away): the cold start's pitch turns cost seconds on
        // such a frame (each a full search) and are for a run's first survey, not for these.
        let mut live = config.clone();
        live.vision.registration.cold_pitch_sweep_deg = 0.0;
        Ok(Some(LiveDetector {
            pipeline: VisionPipeline::new(&live)?,
            map: ServoMap::from_config(config),
            period_ms: 1000 / u64::from(hz),
            last_ms: None,
            standing: None,
            rested_ms: 0,
            board_pose: None,
        }))
    }

    /// The offsets changed: servo angles stand for other joint angles now.
    pub fn retune(&mut self, config: &Config) {
        self.map = ServoMap::from_config(config);
        self.standing = None;
    }

    /// Follows the arm: standing (with its joint angles) or moving.
    pub fn on_bus(&mut self, event: &BusEvent, now_ms: u64) {
        let rest = |servo: &[i32; 6]| servo.map(f64::from);
        match event {
            BusEvent::Connected { pose, .. }
            | BusEvent::MoveDone { pose, .. }
            | BusEvent::Stopped { pose, .. } => {
                let (q, _) = self.map.joints_from_servos(&rest(pose));
                self.standing = Some(q);
                self.rested_ms = now_ms;
            }
            BusEvent::MoveStarted { .. } | BusEvent::Sending { .. } => self.standing = None,
            BusEvent::Fault {
                pose_known: false, ..
            } => self.standing = None,
            _ => {}
        }
    }

    /// The board pose the last detected frame registered itself, once.
    pub fn take_board_pose(&mut self) -> Option<crate::vision::geometry::BoardPose> {
        self.board_pose.take()
    }

    /// Detects on `frame` when it is due, the arm stood still when it was taken, and the
    /// pipeline can place the cubes.
    pub fn on_frame(&mut self, frame: &Frame) -> Option<Result<LiveDetections, VisionError>> {
        let q = self.standing?;
        if frame.timestamp_ms < self.rested_ms {
            return None;
        }
        if self
            .last_ms
            .is_some_and(|t| frame.timestamp_ms < t.saturating_add(self.period_ms))
        {
            return None;
        }
        self.last_ms = Some(frame.timestamp_ms);
        Some(self.pipeline.process(frame, &q).map(|report| {
            let pose_from_frame = report.workspace_found
                && !matches!(report.pose_source.as_str(), "fallback" | "none");
            self.board_pose = if pose_from_frame {
                self.pipeline.last_good()
            } else {
                None
            };
            LiveDetections {
                rows: report
                    .detections
                    .into_iter()
                    .map(|d| LiveRow {
                        color: d.color,
                        pixel: d.pixel,
                        robot_mm: d.robot_mm,
                        area_px: d.area_px,
                        yaw_deg: d.yaw_deg,
                    })
                    .collect(),
                pose_source: report.pose_source,
                pose_from_frame,
                frame_ms: frame.timestamp_ms,
            }
        }))
    }
}
