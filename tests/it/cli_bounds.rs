//! Numbers on the command line are held to what the program can honour, checked before
//! anything is read or run, and a refused huge number is shown short (`1e308`, not 309 digits).

use super::hostile::{refused, visarm};
use std::ffi::OsStr;

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

const PHOTOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/opencv-left");

/// A clap refusal: exit 2, the first line names the flag and the reason.
fn refused_by_clap(out: &std::process::Output, wanted: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let first = err.lines().next().unwrap_or_default();
    assert!(first.contains(wanted), "`{wanted}` not in: {err}");
}

#[test]
fn the_console_refuses_a_time_scale_the_simulator_cannot_honour() {
    for scale in ["1e-300", "0.001", "100", "0"] {
        let out = visarm(&[os("--time-scale"), os(scale)]);
        refused_by_clap(
            &out,
            &format!(
                "invalid value '{scale}' for '--time-scale <F>': '{scale}' is not a live time scale"
            ),
        );
    }
}

#[test]
fn sim_device_refuses_a_time_scale_of_1e308() {
    let out = visarm(&[
        os("sim"),
        os("device"),
        os("--pty"),
        os("--time-scale"),
        os("1e308"),
    ]);
    refused_by_clap(&out, "from 0.01 to 10");
    assert!(out.stdout.is_empty());
}

#[test]
fn detect_refuses_joints_outside_the_soft_limits_before_reading_the_image() {
    let out = visarm(&[
        os("detect"),
        os("--joints"),
        os("1000,0,0,0"),
        os("--image"),
        os("/no/such/image.png"),
    ]);
    refused(
        &out,
        "--joints: q1 = 1000 deg is outside the soft limits -80..90 deg of joints.base",
    );
}

#[test]
fn sim_render_refuses_joints_outside_the_soft_limits_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let out = visarm(&[
        os("sim"),
        os("render"),
        os("--joints"),
        os("0,0,0,0,1e300"),
        os("--out"),
        dir.as_os_str(),
    ]);
    refused(
        &out,
        "--joints: q5 = 1e300 deg is outside the soft limits -90..90 deg of joints.wrist_roll",
    );
    assert!(!dir.exists());
}

#[test]
fn calibrate_refuses_a_2x2_pattern_before_opencv_sees_it() {
    let out = visarm(&[
        os("calibrate"),
        os("--images"),
        os(PHOTOS),
        os("--pattern"),
        os("2x2"),
        os("--square-mm"),
        os("25"),
    ]);
    refused(
        &out,
        "--pattern 2x2: expected inner corners as COLSxROWS, e.g. 9x6 (each 3..100)",
    );
}

#[test]
fn calibrate_refuses_a_square_of_1e308_mm_in_a_short_line() {
    let out = visarm(&[
        os("calibrate"),
        os("--images"),
        os(PHOTOS),
        os("--pattern"),
        os("9x6"),
        os("--square-mm"),
        os("1e308"),
    ]);
    let line = refused(
        &out,
        "--square-mm 1e308: outside the allowed range 0.01..1000",
    );
    assert!(line.len() < 200, "{line}");
}

#[test]
fn calibrate_takes_the_smallest_pattern_without_an_opencv_assertion() {
    let out = visarm(&[
        os("calibrate"),
        os("--images"),
        os(PHOTOS),
        os("--pattern"),
        os("3x3"),
        os("--square-mm"),
        os("25"),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("OpenCV") && !err.contains("Assertion"),
        "{err}"
    );
    assert_eq!(
        err.lines().count(),
        usize::from(!out.status.success()),
        "{err}"
    );
}
