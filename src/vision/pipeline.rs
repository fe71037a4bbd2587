//! The per-frame pipeline: register the board (tracked from the last good pose or FK; the
//! whole-grid finder as a second try; the last good pose as a declared fallback), then the
//! colour detection inside the board's outline (`detect.rs`; `reference.rs` the same the plain
//! way, to compare against).

mod detect;
mod reference;

use super::VisionError;
use super::color::ColorTable;
use super::cubes::{Detection, MaybeHidden};
use super::geometry::{BoardPose, Intrinsics};
use super::gray::{gray_into, gray_into_threads};
use super::markers::MarkerLayout;
use super::register::{BoardFix, PoseCheck, PoseSource, Registrar, RegistrationMiss};
use crate::camera::Frame;
use crate::config::{Config, RegistrationMethod, Vision};
use crate::joint::ArmJointsDeg;
use crate::kinematics::DhChain;
use crate::workspace::{BoardGeometry, CameraMount};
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
    /// How the pose was chosen: the hypotheses the whole board was judged against, the
    /// chosen one's score and the runner-up's (checkerboard methods).
    pub pose_check: Option<PoseCheck>,
    pub detections: Vec<Detection>,
    /// Blobs of a cube's colour and size but not of its shape (cut by something in front):
    /// a cube may be hidden there. Left out of the JSON when there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub maybe_hidden: Vec<MaybeHidden>,
}

/// A board pose for this frame, and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Registered {
    pub pose: Option<BoardPose>,
    pub fix: Option<BoardFix>,
    /// How the whole board judged the pose (a fresh one's, or a fallback's re-check).
    pub check: Option<PoseCheck>,
    pub source: &'static str,
    pub note: Option<String>,
}

pub struct VisionPipeline {
    pub intrinsics: Intrinsics,
    pub board: BoardGeometry,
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
    mount: CameraMount,
    chain: DhChain,
    last_good: Option<BoardPose>,
    /// The corners `last_good` was solved from, when tracked (feature id, refined pixel): the
    /// next frame's refinement starts there.
    last_corners: Vec<(usize, [f64; 2])>,
    /// The detection's buffers, reused from frame to frame.
    work: detect::Work,
    /// The grey image registration reads, reused from frame to frame.
    gray: Mat,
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
            board: BoardGeometry::from_config(&config.board),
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
            mount: CameraMount::from_config(&config.camera.mount),
            chain: DhChain { rows: config.dh },
            last_good: None,
            last_corners: Vec::new(),
            work: detect::Work::new(v),
            gray: Mat::default(),
        })
    }

    /// The board pose the model expects with the arm at `q` (FK and the camera mount).
    pub fn fk_pose(&self, q: &ArmJointsDeg) -> BoardPose {
        let cam = self.mount.camera_to_robot(&self.chain, q);
        cam.inverse() * self.board.to_robot
    }

    /// Seeds the tracking with a pose (e.g. from an empty-board registration).
    pub fn set_last_good(&mut self, pose: Option<BoardPose>) {
        self.last_good = pose;
        self.last_corners.clear();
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
                Err(miss) => return self.fall_back(gray, miss.reason),
            }
        }
        // From the last good pose first (cheapest: the fine pass alone; then no search), then
        // from FK with the search.
        if let Some(last) = self.last_good {
            if let Some(fix) = r.refine_close_from(gray, &last, &self.last_corners)? {
                return Ok(self.accept(fix));
            }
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
            for [base, pitch] in cold_sweep(&self.registration) {
                let mut turned = *q;
                turned[0] += base;
                turned[3] += pitch;
                if let Ok(fix) = r.track(gray, &self.fk_pose(&turned), true)? {
                    return Ok(self.accept(fix));
                }
            }
        }
        if let Ok(fix) = r.find_chessboard(gray, &self.last_good.unwrap_or(fk), true)? {
            return Ok(self.accept(fix));
        }
        self.fall_back(gray, note.unwrap_or_default())
    }

    /// No pose from this frame: the last good one if the whole board model still fits it
    /// (declared as a fallback), or none.
    fn fall_back(&self, gray: &Mat, note: String) -> Result<Registered, VisionError> {
        // Per frame, so trace: at the live detections' rate a debug line would fill the
        // console's Log panel (the frame's report and the Live panel carry the reason).
        let none = |why: String| {
            tracing::trace!("no board pose in this frame: {why}");
            Registered {
                pose: None,
                fix: None,
                check: None,
                source: "none",
                note: Some(why),
            }
        };
        let Some(pose) = self.last_good else {
            return Ok(none(format!(
                "{note}; no earlier board pose to fall back on"
            )));
        };
        Ok(match self.registrar().verify(gray, &pose)? {
            Ok(check) => {
                tracing::trace!("the last good board pose stands in for this frame's: {note}");
                Registered {
                    pose: Some(pose),
                    fix: None,
                    check: Some(check),
                    source: "fallback",
                    note: Some(format!(
                        "{note}; using the last good board pose (the board model still fits it)"
                    )),
                }
            }
            Err(why) => none(format!(
                "{note}; the last good board pose no longer fits this frame ({why})"
            )),
        })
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
            RegistrationMethod::Checkerboard => r.find_chessboard(gray, &prior, false)?,
        };
        if let Ok(f) = &fix {
            self.last_good = Some(f.pose);
            self.last_corners.clear();
        }
        Ok(fix)
    }

    fn accept(&mut self, fix: BoardFix) -> Registered {
        self.last_good = Some(fix.pose);
        self.last_corners.clear();
        if fix.source == PoseSource::Tracked {
            self.last_corners.extend(
                fix.corner_ids
                    .iter()
                    .copied()
                    .zip(fix.corners_px.iter().copied()),
            );
        }
        Registered {
            pose: Some(fix.pose),
            source: match fix.source {
                PoseSource::Chessboard => "chessboard",
                PoseSource::Tracked => "tracked",
                PoseSource::Aruco => "aruco",
            },
            check: fix.check.clone(),
            fix: Some(fix),
            note: None,
        }
    }

    /// The whole pipeline on a survey frame taken with the arm commanded to `q`.
    pub fn process(&mut self, frame: &Frame, q: &ArmJointsDeg) -> Result<FrameReport, VisionError> {
        let bgr = frame_view(frame)?;
        let mut gray = std::mem::take(&mut self.gray);
        let threads = self.settings.detect_threads as usize;
        let reg = frame_view(frame)
            .and_then(|_| {
                let (w, h) = (frame.width_px as i32, frame.height_px as i32);
                gray_into_threads(&frame.bgr, w, h, &mut gray, threads)
            })
            .and_then(|()| self.register(&gray, q));
        self.gray = gray;
        let reg = reg?;
        let detections = self.detect(&bgr, reg.pose)?;
        let maybe_hidden = self.hidden_noted();
        Ok(FrameReport {
            workspace_found: reg.pose.is_some(),
            corners_used: reg.fix.as_ref().map_or(0, |f| f.corners_used),
            reprojection_rms_px: reg.fix.as_ref().map(|f| f.rms_px),
            pose_source: reg.source.to_string(),
            registration_note: reg.note,
            pose_check: reg.check,
            detections,
            maybe_hidden,
        })
    }

    /// Pixel-only detections on the whole image (no board, area limits from the config).
    pub fn process_whole_image(&mut self, frame: &Frame) -> Result<FrameReport, VisionError> {
        let bgr = frame_view(frame)?;
        let detections = self.detect(&bgr, None)?;
        Ok(FrameReport {
            workspace_found: false,
            corners_used: 0,
            reprojection_rms_px: None,
            pose_source: "none".into(),
            registration_note: None,
            pose_check: None,
            detections,
            maybe_hidden: self.hidden_noted(),
        })
    }

    /// The last detection's maybe-hidden blobs, each traced: per frame, so at trace level (the
    /// console's Log panel stays quiet at the live detections' rate; the frame's report
    /// carries them, and one-shot commands log them).
    pub fn hidden_noted(&self) -> Vec<MaybeHidden> {
        let hidden = self.maybe_hidden().to_vec();
        for h in &hidden {
            tracing::trace!("{h}");
        }
        hidden
    }
}

/// A frame's grey image (as OpenCV's `COLOR_BGR2GRAY`) into `gray`, the frame checked for size.
pub fn frame_gray(frame: &Frame, gray: &mut Mat) -> Result<(), VisionError> {
    frame_view(frame)?;
    gray_into(
        &frame.bgr,
        frame.width_px as i32,
        frame.height_px as i32,
        gray,
    )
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

/// The turns `+s, -s, +2s, -2s, ..` up to `sweep`, after 0.
fn turns(sweep_deg: f64, step_deg: f64) -> impl Iterator<Item = f64> {
    let steps = (sweep_deg / step_deg).floor() as usize;
    std::iter::once(0.0).chain((1..=steps).flat_map(move |k| {
        let d = k as f64 * step_deg;
        [d, -d]
    }))
}

/// The cold start's predictions to try, as (base, wrist pitch) turns of FK, nearest first:
/// every base turn (a base bias turns the view about the base axis), then each pitch turn
/// with the base as FK has it (a pitch bias or a bent bracket moves the view up or down the
/// image; the search's shifts cover a base bias beside it, and every pair would cost a full
/// search each). FK itself, (0, 0), is not in the list. The turns are predictions only: a
/// pitch beyond its soft limit is fine.
fn cold_sweep(r: &crate::config::Registration) -> Vec<[f64; 2]> {
    let bases = turns(r.cold_base_sweep_deg, r.cold_base_step_deg).map(|base| [base, 0.0]);
    let pitches = turns(r.cold_pitch_sweep_deg, r.cold_pitch_step_deg).map(|pitch| [0.0, pitch]);
    bases.chain(pitches.skip(1)).skip(1).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cold_sweep_turns_the_base_then_the_pitch() {
        let mut r = crate::config::shipped().vision.registration;
        r.cold_base_sweep_deg = 2.0;
        r.cold_base_step_deg = 1.0;
        r.cold_pitch_sweep_deg = 3.0;
        r.cold_pitch_step_deg = 3.0;
        let bases = [0.0, 1.0, -1.0, 2.0, -2.0];
        let want = [
            [1.0, 0.0],
            [-1.0, 0.0],
            [2.0, 0.0],
            [-2.0, 0.0],
            [0.0, 3.0],
            [0.0, -3.0],
        ];
        assert_eq!(cold_sweep(&r), want.to_vec());
        // No pitch sweep: the base turns alone, as configs before the key had.
        r.cold_pitch_sweep_deg = 0.0;
        let alone: Vec<[f64; 2]> = bases.iter().skip(1).map(|&b| [b, 0.0]).collect();
        assert_eq!(cold_sweep(&r), alone);
    }
}
