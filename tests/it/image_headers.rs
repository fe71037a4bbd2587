//! An image's size is read from its header and held against `[camera]` (or the largest frame
//! the config allows) before anything is decoded: a header that claims 20000x20000 costs a
//! line of error, not 2.4 GB and 14 s.

use super::hostile::{jpeg_claiming, png_claiming, real_png, refused, visarm};
use std::ffi::OsStr;
use std::time::{Duration, Instant};
use visarm::camera::folder::FolderSource;
use visarm::camera::{FrameSource, ImageError, SizeRule, read_image};

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

/// A refusal of a bomb must not have decoded it: well under the seconds a decode takes.
const QUICK: Duration = Duration::from_secs(3);

#[test]
fn detect_refuses_a_png_claiming_20000_squared_before_decoding() {
    let tmp = tempfile::tempdir().unwrap();
    let bomb = tmp.path().join("bomb.png");
    std::fs::write(&bomb, png_claiming(20_000, 20_000)).unwrap();
    let out = visarm(&[os("detect"), os("--image"), bomb.as_os_str()]);
    refused(
        &out,
        "bomb.png: the header says 20000x20000 px but the camera is calibrated at 1280x720 px",
    );
}

#[test]
fn detect_whole_image_refuses_a_png_beyond_the_largest_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let bomb = tmp.path().join("bomb.png");
    std::fs::write(&bomb, png_claiming(30_000, 30_000)).unwrap();
    let out = visarm(&[
        os("detect"),
        os("--whole-image"),
        os("--image"),
        bomb.as_os_str(),
    ]);
    let line = refused(
        &out,
        "the header says 30000x30000 px, larger than the 3840x2160 px allowed",
    );
    // It was asked for with --whole-image: the refusal does not suggest it.
    assert!(!line.contains("use --whole-image"), "{line}");
}

#[test]
fn register_refuses_a_jpeg_claiming_20000_squared() {
    let tmp = tempfile::tempdir().unwrap();
    let bomb = tmp.path().join("bomb.jpg");
    std::fs::write(&bomb, jpeg_claiming(20_000, 20_000)).unwrap();
    let out = visarm(&[os("register"), os("--image"), bomb.as_os_str()]);
    refused(&out, "bomb.jpg: the header says 20000x20000 px");
}

#[test]
fn calibrate_refuses_a_bomb_among_its_images() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("a.png"), png_claiming(20_000, 20_000)).unwrap();
    let out = visarm(&[
        os("calibrate"),
        os("--images"),
        tmp.path().as_os_str(),
        os("--pattern"),
        os("9x6"),
        os("--square-mm"),
        os("25"),
    ]);
    refused(&out, "a.png: the header says 20000x20000 px, larger than");
}

#[test]
fn the_library_refuses_before_decoding_and_quickly() {
    let tmp = tempfile::tempdir().unwrap();
    let bomb = tmp.path().join("bomb.png");
    std::fs::write(&bomb, png_claiming(30_000, 30_000)).unwrap();
    let start = Instant::now();
    let err = read_image(&bomb, SizeRule::at_most_max()).unwrap_err();
    assert!(start.elapsed() < QUICK, "{:?}", start.elapsed());
    assert!(
        matches!(
            err,
            ImageError::Size {
                width: 30_000,
                height: 30_000,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn a_replayed_frame_is_checked_on_its_header() {
    let tmp = tempfile::tempdir().unwrap();
    let bomb = tmp.path().join("000001.png");
    std::fs::write(&bomb, png_claiming(30_000, 30_000)).unwrap();
    let start = Instant::now();
    let err = match visarm::record::replay::read_png(&bomb) {
        Ok(_) => panic!("a bomb was decoded"),
        Err(e) => e,
    };
    assert!(start.elapsed() < QUICK);
    assert!(err.to_string().contains("header says 30000x30000"), "{err}");
}

#[test]
fn a_camera_folder_refuses_a_frame_of_another_size() {
    let tmp = tempfile::tempdir().unwrap();
    real_png(&tmp.path().join("a.png"), 64, 48);
    let mut source = FolderSource::open(tmp.path(), 100)
        .unwrap()
        .sized(SizeRule::Camera {
            width_px: 1280,
            height_px: 720,
        });
    let err = source.next_frame(Duration::ZERO).unwrap_err();
    assert!(
        err.to_string()
            .contains("the header says 64x48 px but the camera is calibrated at 1280x720 px"),
        "{err}"
    );
}

#[test]
fn a_real_image_within_the_rule_is_read() {
    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("ok.png");
    real_png(&f, 64, 48);
    let frame = read_image(&f, SizeRule::at_most_max()).unwrap();
    assert_eq!((frame.width_px, frame.height_px), (64, 48));
    assert_eq!(frame.pixel(3, 3), Some([128, 128, 128]));
}

#[test]
fn a_truncated_image_says_it_cannot_be_decoded_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("cut.png");
    std::fs::write(&f, png_claiming(1280, 720)).unwrap();
    let out = visarm(&[os("detect"), os("--image"), f.as_os_str()]);
    refused(&out, "cut.png: cannot be decoded");
}

#[test]
fn text_named_png_is_not_an_image() {
    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("notes.png");
    std::fs::write(&f, "not an image").unwrap();
    let out = visarm(&[os("detect"), os("--image"), f.as_os_str()]);
    refused(&out, "notes.png: not a readable image");
}

/// A BMP whose header says `width` x `height` (negative: rows stored top-down), 24-bit, with
/// its pixels.
fn bmp(width: i32, height: i32) -> Vec<u8> {
    let row = (width as usize * 3).div_ceil(4) * 4;
    let data = row * height.unsigned_abs() as usize;
    let mut b = Vec::new();
    b.extend_from_slice(b"BM");
    b.extend_from_slice(&(54 + data as u32).to_le_bytes());
    b.extend_from_slice(&[0; 4]);
    b.extend_from_slice(&54u32.to_le_bytes());
    b.extend_from_slice(&40u32.to_le_bytes());
    b.extend_from_slice(&width.to_le_bytes());
    b.extend_from_slice(&height.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&24u16.to_le_bytes());
    b.extend_from_slice(&[0; 4]);
    b.extend_from_slice(&(data as u32).to_le_bytes());
    b.extend_from_slice(&[0; 16]);
    b.resize(54 + data, 100);
    b
}

#[test]
fn a_top_down_bmp_has_its_true_height() {
    // Its height is negative in the header: it read as 4294967248 and was refused.
    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("top-down.bmp");
    std::fs::write(&f, bmp(64, -48)).unwrap();
    let frame = read_image(&f, SizeRule::at_most_max()).unwrap();
    assert_eq!((frame.width_px, frame.height_px), (64, 48));
    let bomb = tmp.path().join("bomb.bmp");
    let mut header = bmp(64, -48);
    header[22..26].copy_from_slice(&(-30_000i32).to_le_bytes());
    header[18..22].copy_from_slice(&30_000i32.to_le_bytes());
    std::fs::write(&bomb, header).unwrap();
    let err = read_image(&bomb, SizeRule::at_most_max()).unwrap_err();
    assert!(err.to_string().contains("header says 30000x30000"), "{err}");
}
