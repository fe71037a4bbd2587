//! A real camera: OpenCV `VideoCapture` on a V4L2 device (the D435i's colour stream is a UVC
//! device) on its own thread, newest frame wins ([`super::newest`]). A missing device or one
//! that delivers another size than the calibration is a clear error.

use super::newest::{NewestThread, Running, Turn};
use super::{CameraError, Frame, FrameSource};
use crossbeam_channel::RecvTimeoutError;
use opencv::prelude::*;
use opencv::videoio::{
    CAP_PROP_FPS, CAP_PROP_FRAME_HEIGHT, CAP_PROP_FRAME_WIDTH, CAP_V4L2, VideoCapture,
};
use std::time::{Duration, Instant};

/// What to open and what it must deliver (from `[camera]`).
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceSettings {
    /// `/dev/video0` or a bare index such as `0`.
    pub device: String,
    pub width_px: u32,
    pub height_px: u32,
    pub fps: u32,
}

pub struct DeviceSource {
    thread: NewestThread<Result<Frame, CameraError>>,
}

impl DeviceSource {
    /// Opens the device and checks its first frame's size before the thread starts.
    pub fn open(settings: &DeviceSettings) -> Result<Self, CameraError> {
        let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
        let mut cap = open_capture(&settings.device)?;
        let set =
            |cap: &mut VideoCapture, prop: i32, v: f64| cap.set(prop, v).map_err(device_error);
        set(&mut cap, CAP_PROP_FRAME_WIDTH, f64::from(settings.width_px))?;
        set(
            &mut cap,
            CAP_PROP_FRAME_HEIGHT,
            f64::from(settings.height_px),
        )?;
        set(&mut cap, CAP_PROP_FPS, f64::from(settings.fps))?;
        let mut mat = opencv::core::Mat::default();
        if !cap.read(&mut mat).map_err(device_error)? || mat.empty() {
            return Err(CameraError::Device(format!(
                "{}: opened but delivered no frame",
                settings.device
            )));
        }
        check_size(&mat, settings)?;
        let wanted = settings.clone();
        let start = Instant::now();
        let mut seq = 0u64;
        let mut first = true;
        let thread = NewestThread::spawn("camera", move |_: &Running| {
            if !first {
                seq += 1;
                match cap.read(&mut mat) {
                    Ok(true) if !mat.empty() => {}
                    _ => {
                        return Turn::Last(Err(CameraError::Device(
                            "the camera stopped delivering frames".into(),
                        )));
                    }
                }
            }
            first = false;
            let item = check_size(&mat, &wanted)
                .and_then(|()| Frame::from_mat(&mat, seq, start.elapsed().as_millis() as u64));
            if item.is_err() {
                Turn::Last(item)
            } else {
                Turn::Item(item)
            }
        })
        .map_err(|e| CameraError::Device(format!("cannot start the camera thread: {e}")))?;
        Ok(DeviceSource { thread })
    }

    /// Stops the thread and waits for it (at most one frame period).
    pub fn stop(&mut self) {
        self.thread.stop();
    }
}

impl FrameSource for DeviceSource {
    fn next_frame(&mut self, timeout: Duration) -> Result<Frame, CameraError> {
        match self.thread.items().recv_timeout(timeout) {
            Ok(item) => item,
            Err(RecvTimeoutError::Timeout) => Err(CameraError::Timeout),
            Err(RecvTimeoutError::Disconnected) => Err(CameraError::Closed),
        }
    }
}

fn device_error(e: opencv::Error) -> CameraError {
    CameraError::Device(e.to_string())
}

/// A device path or index through V4L2; a missing device is an error, not a closed capture.
fn open_capture(device: &str) -> Result<VideoCapture, CameraError> {
    let cap = match device.parse::<i32>() {
        Ok(index) => VideoCapture::new(index, CAP_V4L2),
        Err(_) => {
            if !std::path::Path::new(device).exists() {
                return Err(CameraError::Device(format!(
                    "{device}: no such camera device"
                )));
            }
            VideoCapture::from_file(device, CAP_V4L2)
        }
    }
    .map_err(device_error)?;
    if !cap.is_opened().map_err(device_error)? {
        return Err(CameraError::Device(format!(
            "{device}: cannot open the camera (V4L2)"
        )));
    }
    Ok(cap)
}

/// The frame must have the calibration's size: intrinsics do not carry over to another one.
fn check_size(mat: &opencv::core::Mat, s: &DeviceSettings) -> Result<(), CameraError> {
    let (w, h) = (mat.cols(), mat.rows());
    if (w, h) != (s.width_px as i32, s.height_px as i32) {
        return Err(CameraError::Device(format!(
            "{}: delivers {w}x{h} px but the camera is calibrated at {}x{} px",
            s.device, s.width_px, s.height_px
        )));
    }
    Ok(())
}
