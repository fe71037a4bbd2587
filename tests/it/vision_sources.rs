//! Camera sources: a folder of images replays in name order with its frame period and then
//! closes; a missing V4L2 device is a clear error.

use std::time::Duration;
use visarm::camera::device::{DeviceSettings, DeviceSource};
use visarm::camera::folder::FolderSource;
use visarm::camera::{CameraError, FrameSource};

#[test]
fn a_folder_replays_its_images_in_order_then_closes() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/opencv-left");
    let mut source = FolderSource::open(std::path::Path::new(dir), 33).unwrap();
    assert_eq!(source.len(), 13);
    let mut n = 0;
    loop {
        match source.next_frame(Duration::from_millis(10)) {
            Ok(f) => {
                assert_eq!((f.width_px, f.height_px), (640, 480));
                assert_eq!(f.seq, n);
                assert_eq!(f.timestamp_ms, 33 * n);
                n += 1;
            }
            Err(CameraError::Closed) => break,
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(n, 13);
    let empty = tempfile::tempdir().unwrap();
    assert!(FolderSource::open(empty.path(), 33).is_err());
}

#[test]
fn a_missing_camera_device_is_a_clear_error() {
    let settings = DeviceSettings {
        device: "/dev/video-visarm-missing".into(),
        width_px: 1280,
        height_px: 720,
        fps: 30,
    };
    match DeviceSource::open(&settings) {
        Err(CameraError::Device(m)) => assert!(m.contains("no such camera device"), "{m}"),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("opened a missing device"),
    }
}
