//! The per-frame pipeline: register the board (tracked from the last good pose or FK; the
//! whole-grid finder as a second try; the last good pose as a declared fallback), then the
//! colour detection inside the board's outline (`detect.rs`; `reference.rs` the same the plain
//! way, to compare against).

mod detect;
mod reference;

use super::VisionError;
use super::board::BoardModel;
use super::color::ColorTable;
use super::cubes::Detection;
use super::geometry::{BoardPose, Intrinsics, board_to_robot, camera_to_robot_fk};
use super::markers::MarkerLayout;
use super::register::{BoardFix, PoseSource, Registrar, RegistrationMiss};
use crate::camera::Frame;
use crate::config::{Config, RegistrationMethod, Vision};
use crate::joint::ArmJointsDeg;
use crate::kinematics::Arm;
use nalgebra::Isometry3;
use opencv::boxed_ref::BoxedRef;
use opencv::core::{Mat, Point, Ptr, Size};
use opencv::imgproc::CLAHE;
use opencv::prelude::MatTraitConst;

/// What one frame gave: how the board was registered and the cubes found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrameReport {
    pub workspace_found: bool,
    pub corners_used: usize,
    pub reprojection_rms_px: Option<f64>,
    /// "tracked", "chessboard", "aruco", "fallback" (last good pose reused) or "none".
    pub pose_source: String,
    /// Why the frame's own registration failed, when it did.
    pub registration_note: Option<String>,
    pub detections: Vec<Detection>,
}

/// A board pose for this frame, and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Registered {
    pub pose: Option<BoardPose>,
    pub fix: Option<BoardFix>,
    pub source: &'static str,
    pub note: Option<String>,
}

pub struct VisionPipeline {
    pub intrinsics: Intrinsics,
    pub board: BoardModel,
    pub settings: Vision,
    registration: crate::config::Registration,
    /// `[workspace] method`.
    pub method: RegistrationMethod,
    markers: Option<MarkerLayout>,
    min_markers: usize,
    colors: ColorTable,
    /// OpenCV's CLAHE and opening kernel, for `detect_full_region`.
    clahe: Ptr<CLAHE>,
    open_kernel: Mat,
    board_to_robot: Isometry3<f64>,
    config: Config,
    arm: Arm,
    last_good: Option<BoardPose>,
    /// The detection's buffers, reused from frame to frame.
    work: detect::Work,
}

impl VisionPipeline {
    pub fn new(config: &Config) -> Result<Self, VisionError> {
        let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
        let v = &config.vision;
        let tiles = v.clahe_tiles as i32;
        let clahe = opencv::imgproc::create_clahe(v.clahe_clip_limit, Size::new(tiles, tiles))?;
        let k = v.open_px as i32;
        let open_kernel = opencv::imgproc::get_structuring_element(
            opencv::imgproc::MORPH_RECT,
            Size::new(k, k),
            Point::new(-1, -1),
        )?;
        Ok(VisionPipeline {
            intrinsics: Intrinsics::from_config(&config.camera)?,
            board: BoardModel::from_config(&config.board),
            settings: v.clone(),
            registration: v.registration.clone(),
            method: config.workspace.method,
            markers: match config.workspace.method {
                RegistrationMethod::Aruco => Some(MarkerLayout::new(&config.workspace.aruco)?),
                RegistrationMethod::Checkerboard => None,
            },
            min_markers: config.workspace.aruco.min_markers as usize,
            colors: ColorTable::new(&config.colors),
            clahe,
            open_kernel,
            board_to_robot: board_to_robot(config),
            config: config.clone(),
            arm: Arm::from_config(config),
            last_good: None,
            work: detect::Work::new(v),
        })
    }

    /// The board pose the model expects with the arm at `q` (FK and the camera mount).
    pub fn fk_pose(&self, q: &ArmJointsDeg) -> BoardPose {
        let cam = camera_to_robot_fk(&self.config, &self.arm.chain, q);
        cam.inverse() * self.board_to_robot
    }

    /// Seeds the tracking with a pose (e.g. from an empty-board registration).
    pub fn set_last_good(&mut self, pose: Option<BoardPose>) {
        self.last_good = pose;
    }

    pub fn last_good(&self) -> Option<BoardPose> {
        self.last_good
    }

    pub fn registrar(&self) -> Registrar<'_> {
        Registrar {
            intrinsics: &self.intrinsics,
            board: &self.board,
            settings: &self.registration,
            markers: self.markers.as_ref(),
            min_markers: self.min_markers,
        }
    }

    /// Registers the board in `gray` with the arm commanded to `q`.
    pub fn register(&mut self, gray: &Mat, q: &ArmJointsDeg) -> Result<Registered, VisionError> {
        let fk = self.fk_pose(q);
        let r = self.registrar();
        let mut note = None;
        if self.method == RegistrationMethod::Aruco {
            match r.find_markers(gray, &self.last_good.unwrap_or(fk))? {
                Ok(fix) => return Ok(self.accept(fix)),
                Err(miss) => return Ok(self.fall_back(miss.reason)),
            }
        }
        // From the last good pose first (cheap: no search), then from FK with the search.
        if let Some(last) = self.last_good {
            match r.track(gray, &last, false)? {
                Ok(fix) => return Ok(self.accept(fix)),
                Err(miss) => note = Some(miss.reason),
            }
        }
        match r.track(gray, &fk, true)? {
            Ok(fix) => return Ok(self.accept(fix)),
            Err(miss) => {
                note = Some(note.map_or(miss.reason.clone(), |n| {
                    format!("{n}; from FK: {}", miss.reason)
                }))
            }
        }
        if self.last_good.is_none() {
            for delta in base_sweep(&self.registration) {
                let mut turned = *q;
                turned[0] += delta;
                if let Ok(fix) = r.track(gray, &self.fk_pose(&turned), true)? {
                    return Ok(self.accept(fix));
                }
            }
        }
        if let Some(fix) = r.find_chessboard(gray, &self.last_good.unwrap_or(fk))?
            && fix.rms_px <= self.registration.max_rms_px
        {
            return Ok(self.accept(fix));
        }
        Ok(self.fall_back(note.unwrap_or_default()))
    }

    /// No pose from this frame: the last good one, declared, or none.
    fn fall_back(&self, note: String) -> Registered {
        match self.last_good {
            Some(pose) => Registered {
                pose: Some(pose),
                fix: None,
                source: "fallback",
                note: Some(format!("{note}; using the last good board pose")),
            },
            None => Registered {
                pose: None,
                fix: None,
                source: "none",
                note: Some(format!("{note}; no earlier board pose to fall back on")),
            },
        }
    }

    /// Empty-board registration (seeds the tracking): the whole-grid finder, or the markers
    /// with `method = "aruco"`. Why it failed when it did.
    pub fn register_empty(
        &mut self,
        gray: &Mat,
        q: &ArmJointsDeg,
    ) -> Result<Result<BoardFix, RegistrationMiss>, VisionError> {
        let prior = self.last_good.unwrap_or_else(|| self.fk_pose(q));
        let r = self.registrar();
        let fix = match self.method {
            RegistrationMethod::Aruco => r.find_markers(gray, &prior)?,
            RegistrationMethod::Checkerboard => match r.find_chessboard(gray, &prior)? {
                Some(f) if f.rms_px <= self.registration.max_rms_px => Ok(f),
                Some(f) => Err(RegistrationMiss {
                    corners_found: f.corners_used,
                    rms_px: Some(f.rms_px),
                    reason: format!(
                        "reprojection RMS {:.2} px is above vision.registration.max_rms_px {} px",
                        f.rms_px, self.registration.max_rms_px
                    ),
                }),
                None => Err(RegistrationMiss {
                    corners_found: 0,
                    rms_px: None,
                    reason: format!(
                        "OpenCV's chessboard finder did not find the {} x {} inner corners \
                         (is the whole board in view and nothing on it?)",
                        self.board.cols, self.board.rows
                    ),
                }),
            },
        };
        if let Ok(f) = &fix {
            self.last_good = Some(f.pose);
        }
        Ok(fix)
    }

    fn accept(&mut self, fix: BoardFix) -> Registered {
        self.last_good = Some(fix.pose);
        Registered {
            pose: Some(fix.pose),
            source: match fix.source {
                PoseSource::Chessboard => "chessboard",
                PoseSource::Tracked => "tracked",
                PoseSource::Aruco => "aruco",
            },
            fix: Some(fix),
            note: None,
        }
    }

    /// The whole pipeline on a survey frame taken with the arm commanded to `q`.
    pub fn process(&mut self, frame: &Frame, q: &ArmJointsDeg) -> Result<FrameReport, VisionError> {
        let bgr = frame_view(frame)?;
        let mut gray = Mat::default();
        opencv::imgproc::cvt_color_def(&bgr, &mut gray, opencv::imgproc::COLOR_BGR2GRAY)?;
        let reg = self.register(&gray, q)?;
        let detections = self.detect(&bgr, reg.pose)?;
        Ok(FrameReport {
            workspace_found: reg.pose.is_some(),
            corners_used: reg.fix.as_ref().map_or(0, |f| f.corners_used),
            reprojection_rms_px: reg.fix.as_ref().map(|f| f.rms_px),
            pose_source: reg.source.to_string(),
            registration_note: reg.note,
            detections,
        })
    }

    /// Pixel-only detections on the whole image (no board, area limits from the config).
    pub fn process_whole_image(&mut self, frame: &Frame) -> Result<FrameReport, VisionError> {
        let bgr = frame_view(frame)?;
        Ok(FrameReport {
            workspace_found: false,
            corners_used: 0,
            reprojection_rms_px: None,
            pose_source: "none".into(),
            registration_note: None,
            detections: self.detect(&bgr, None)?,
        })
    }
}

/// A frame as a BGR matrix, checked for size.
pub fn frame_mat(frame: &Frame) -> Result<Mat, VisionError> {
    Ok(frame_view(frame)?.try_clone()?)
}

/// A frame's pixels as a BGR matrix without a copy, checked for size.
pub fn frame_view(frame: &Frame) -> Result<BoxedRef<'_, Mat>, VisionError> {
    let expected = frame.width_px as usize * frame.height_px as usize * 3;
    if frame.bgr.len() != expected || frame.width_px == 0 || frame.height_px == 0 {
        return Err(VisionError::Frame(format!(
            "{} bytes for a {}x{} BGR frame (expected {expected})",
            frame.bgr.len(),
            frame.width_px,
            frame.height_px
        )));
    }
    Ok(Mat::new_rows_cols_with_bytes::<opencv::core::Vec3b>(
        frame.height_px as i32,
        frame.width_px as i32,
        &frame.bgr,
    )?)
}

/// The cold start's base offsets to try, nearest first: +s, -s, +2s, -2s, .. up to the sweep.
fn base_sweep(r: &crate::config::Registration) -> Vec<f64> {
    let steps = (r.cold_base_sweep_deg / r.cold_base_step_deg).floor() as usize;
    (1..=steps)
        .flat_map(|k| {
            let d = k as f64 * r.cold_base_step_deg;
            [d, -d]
        })
        .collect()
}
