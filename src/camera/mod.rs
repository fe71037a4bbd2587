//! Camera frames and where they come from: the [`FrameSource`] trait (the simulator's
//! lives in `sim::camera`; an OpenCV device and a recording replay behind the same trait).
//! This module never imports the simulator.

pub mod demand;
pub mod device;
pub mod feed;
pub mod folder;
pub mod image_file;
pub mod newest;
mod quiet;

pub use image_file::{ImageError, SizeRule};

use std::fmt;
use std::path::Path;
use std::time::Duration;

/// One colour image, 8-bit BGR, row-major, no padding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    pub width_px: u32,
    pub height_px: u32,
    pub bgr: Vec<u8>,
    /// Frame number from the source, from 0.
    pub seq: u64,
    /// When it was taken, ms on the source's clock (modelled time for the simulator).
    pub timestamp_ms: u64,
}

impl Frame {
    /// B, G, R of pixel (u, v); `None` outside the frame.
    pub fn pixel(&self, u: u32, v: u32) -> Option<[u8; 3]> {
        if u >= self.width_px || v >= self.height_px {
            return None;
        }
        let i = 3 * (v as usize * self.width_px as usize + u as usize);
        match self.bgr.get(i..i + 3)? {
            &[b, g, r] => Some([b, g, r]),
            _ => None,
        }
    }

    /// A frame from an OpenCV `CV_8UC3` matrix (copied).
    pub fn from_mat(
        mat: &opencv::core::Mat,
        seq: u64,
        timestamp_ms: u64,
    ) -> Result<Frame, CameraError> {
        use opencv::prelude::*;
        if mat.typ() != opencv::core::CV_8UC3 || mat.empty() {
            return Err(CameraError::Device(
                "expected a non-empty 8-bit, 3-channel colour image".into(),
            ));
        }
        let owned;
        let m = if mat.is_continuous() {
            mat
        } else {
            owned = mat
                .try_clone()
                .map_err(|e| CameraError::Device(e.to_string()))?;
            &owned
        };
        let bytes = m
            .data_bytes()
            .map_err(|e| CameraError::Device(e.to_string()))?;
        Ok(Frame {
            width_px: m.cols() as u32,
            height_px: m.rows() as u32,
            bgr: bytes.to_vec(),
            seq,
            timestamp_ms,
        })
    }

    /// A copy as an OpenCV `CV_8UC3` matrix.
    pub fn to_mat(&self) -> opencv::Result<opencv::core::Mat> {
        use opencv::prelude::*;
        let m = opencv::core::Mat::new_rows_cols_with_bytes::<opencv::core::Vec3b>(
            self.height_px as i32,
            self.width_px as i32,
            &self.bgr,
        )?;
        m.try_clone()
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CameraError {
    /// No frame arrived in time.
    Timeout,
    /// The source has stopped.
    Closed,
    Device(String),
}

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CameraError::Timeout => write!(f, "no camera frame arrived in time"),
            CameraError::Closed => write!(f, "the camera source has stopped"),
            CameraError::Device(m) => write!(f, "camera: {m}"),
        }
    }
}

impl std::error::Error for CameraError {}

/// Reads one colour image file whose header's size `rule` allows (see [`image_file`]).
pub fn read_image(path: &Path, rule: SizeRule) -> Result<Frame, ImageError> {
    let mat = image_file::read_color(path, rule)?;
    Frame::from_mat(&mat, 0, 0).map_err(|e| ImageError::Undecodable {
        file: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Anything that yields frames.
pub trait FrameSource {
    /// The newest frame, waiting at most `timeout` for one.
    fn next_frame(&mut self, timeout: Duration) -> Result<Frame, CameraError>;
}

/// `--camera DEVICE|DIR`: a folder of images (a recording's `frames/` when it has one),
/// repeated, else a V4L2 device (`/dev/video4`, or an index) at the config's size and rate.
pub fn open_spec(
    spec: &str,
    camera: &crate::config::Camera,
    period_ms: u64,
) -> Result<Box<dyn FrameSource + Send>, CameraError> {
    let path = Path::new(spec);
    if path.is_dir() {
        let recorded = path.join("frames");
        let dir = if recorded.is_dir() {
            recorded
        } else {
            path.to_path_buf()
        };
        return Ok(Box::new(
            folder::FolderSource::open(&dir, period_ms)?
                .sized(SizeRule::camera(camera))
                .repeating(),
        ));
    }
    let settings = device::DeviceSettings {
        device: spec.to_string(),
        width_px: camera.width_px,
        height_px: camera.height_px,
        fps: camera.fps,
    };
    Ok(Box::new(device::DeviceSource::open(&settings)?))
}
