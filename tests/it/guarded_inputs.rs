//! Every file the program reads goes through one guarded reader: a FIFO, a device, a folder,
//! a missing file and a link that loops are each refused at once with one line naming the
//! file (exit 2), never read, never waited on.

use super::hostile::{fifo, loop_link, refused, visarm};
use std::ffi::OsStr;
use std::path::Path;

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

#[test]
fn detect_refuses_a_fifo_as_its_image() {
    let tmp = tempfile::tempdir().unwrap();
    let f = fifo(tmp.path(), "frame.png");
    let out = visarm(&[os("detect"), os("--image"), f.as_os_str()]);
    refused(&out, "frame.png: a named pipe, not a regular file");
}

#[test]
fn detect_refuses_dev_zero() {
    let out = visarm(&[os("detect"), os("--image"), os("/dev/zero")]);
    refused(&out, "/dev/zero: a character device, not a regular file");
}

#[test]
fn detect_tells_a_missing_file_from_a_folder_and_a_link_loop() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("missing.png");
    refused(
        &visarm(&[os("detect"), os("--image"), missing.as_os_str()]),
        "missing.png: no such file",
    );
    let folder = tmp.path().join("folder.png");
    std::fs::create_dir(&folder).unwrap();
    refused(
        &visarm(&[os("detect"), os("--image"), folder.as_os_str()]),
        "folder.png: a directory, not a regular file",
    );
    let looped = loop_link(tmp.path(), "loop.png");
    refused(
        &visarm(&[os("detect"), os("--image"), looped.as_os_str()]),
        "loop.png: a symbolic link that loops",
    );
}

#[test]
fn register_refuses_a_fifo_as_its_image() {
    let tmp = tempfile::tempdir().unwrap();
    let f = fifo(tmp.path(), "survey.png");
    let out = visarm(&[os("register"), os("--image"), f.as_os_str()]);
    refused(&out, "survey.png: a named pipe");
}

#[test]
fn calibrate_refuses_a_fifo_among_its_images() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/data/opencv-left/left01.jpg"
        ),
        tmp.path().join("a.jpg"),
    )
    .unwrap();
    fifo(tmp.path(), "b.png");
    let out = visarm(&[
        os("calibrate"),
        os("--images"),
        tmp.path().as_os_str(),
        os("--pattern"),
        os("9x6"),
        os("--square-mm"),
        os("25"),
    ]);
    refused(&out, "b.png: a named pipe, not a regular file");
}

#[test]
fn sim_device_refuses_a_fifo_or_dev_zero_as_its_script() {
    let tmp = tempfile::tempdir().unwrap();
    let f = fifo(tmp.path(), "script.toml");
    for script in [f.as_os_str(), os("/dev/zero")] {
        let out = visarm(&[os("sim"), os("device"), os("--pty"), os("--script"), script]);
        refused(&out, "not a regular file: give a fault script in TOML");
        assert!(out.stdout.is_empty(), "no pty was served");
    }
}

#[test]
fn sim_device_refuses_a_huge_script() {
    let tmp = tempfile::tempdir().unwrap();
    let big = tmp.path().join("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(64 * 1024 * 1024)
        .unwrap();
    let out = visarm(&[
        os("sim"),
        os("device"),
        os("--pty"),
        os("--script"),
        big.as_os_str(),
    ]);
    refused(
        &out,
        "big.toml: larger than 256 KiB, too large for a fault script",
    );
}

/// A recorded session (one frame) in `dir`.
fn session(dir: &Path) {
    let frame = visarm::camera::Frame {
        width_px: 8,
        height_px: 6,
        bgr: vec![0; 8 * 6 * 3],
        seq: 0,
        timestamp_ms: 0,
    };
    let config = std::fs::read_to_string(super::hostile::CONFIG).unwrap();
    let mut r = visarm::record::Recorder::create(dir, &config).unwrap();
    r.frame(&frame, [0.0; 5], vec![]).unwrap();
}

#[test]
fn replay_refuses_a_fifo_as_detections_jsonl() {
    let tmp = tempfile::tempdir().unwrap();
    session(tmp.path());
    let detections = tmp.path().join("detections.jsonl");
    std::fs::remove_file(&detections).unwrap();
    fifo(tmp.path(), "detections.jsonl");
    let out = visarm(&[os("replay"), tmp.path().as_os_str(), os("--headless")]);
    refused(&out, "detections.jsonl: a named pipe, not a regular file");
}

#[test]
fn replay_refuses_dev_zero_linked_as_detections_jsonl() {
    let tmp = tempfile::tempdir().unwrap();
    session(tmp.path());
    let detections = tmp.path().join("detections.jsonl");
    std::fs::remove_file(&detections).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &detections).unwrap();
    let out = visarm(&[os("replay"), tmp.path().as_os_str(), os("--headless")]);
    // Refused before it is opened: the link leads out of the recording.
    refused(
        &out,
        "detections.jsonl: a link to /dev/zero outside the recording",
    );
}

#[test]
fn the_console_refuses_a_fifo_as_its_log_file() {
    let tmp = tempfile::tempdir().unwrap();
    let f = fifo(tmp.path(), "console.log");
    let out = visarm(&[os("--log-file"), f.as_os_str()]);
    refused(&out, "console.log: a named pipe, not a regular file");
}

#[test]
fn the_console_refuses_a_device_as_its_log_file() {
    let out = visarm(&[os("--log-file"), os("/dev/zero")]);
    refused(&out, "/dev/zero: a character device");
}

fn calibrate(images: &OsStr) -> std::process::Output {
    visarm(&[
        os("calibrate"),
        os("--images"),
        images,
        os("--pattern"),
        os("9x6"),
        os("--square-mm"),
        os("25"),
    ])
}

#[test]
fn calibrate_tells_a_missing_folder_from_a_file_and_a_link_loop() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("missing");
    refused(
        &calibrate(missing.as_os_str()),
        "missing: no such file or folder: give a folder of images",
    );
    let file = tmp.path().join("photo.png");
    std::fs::write(&file, "x").unwrap();
    refused(
        &calibrate(file.as_os_str()),
        "photo.png: not a folder: give a folder of images",
    );
    let looped = loop_link(tmp.path(), "loop");
    refused(
        &calibrate(looped.as_os_str()),
        "loop: a symbolic link that loops",
    );
}
