//! Recordings: written record by record, read back, played through a pipeline; a damaged or
//! partial recording is a clear error naming the file and what is wrong.

use std::path::Path;
use visarm::camera::Frame;
use visarm::record::{RecordedDetection, Recorder, Recording, ReplayError, TranscriptLine};

const CONFIG: &str = include_str!("../../config/visarm.toml");

/// A frame at the shipped `[camera]` size (replay refuses frames of another size).
fn frame(shade: u8) -> Frame {
    let (w, h) = (1280u32, 720u32);
    let bgr = (0..w * h)
        .flat_map(|i| [shade, (i % 251) as u8, 255 - shade])
        .collect();
    Frame {
        width_px: w,
        height_px: h,
        bgr,
        seq: 0,
        timestamp_ms: 1234,
    }
}

fn detection(x: f64) -> RecordedDetection {
    RecordedDetection {
        color: "red".into(),
        pixel: [x, 20.0],
        area_px: 300.0,
        yaw_deg: 12.0,
        robot_mm: Some([200.0 + x, 10.0, 30.0]),
    }
}

fn session(dir: &Path) {
    let mut r = Recorder::create(dir, CONFIG).unwrap();
    r.frame(
        &frame(10),
        [-6.0, 29.0, 77.0, 90.0, -10.0],
        vec![detection(5.0)],
    )
    .unwrap();
    r.frame(&frame(200), [-6.0, 29.0, 77.0, 90.0, -10.0], vec![])
        .unwrap();
    // A run reads the pose back first: a session with steps has serial lines.
    r.transcript(&[TranscriptLine {
        t_ms: 0,
        dir: "tx".into(),
        line: "GET".into(),
    }])
    .unwrap();
    r.event("look at the board".into(), "1 cube".into())
        .unwrap();
}

/// A "pipeline" that finds one red cube on dark frames, none on bright ones.
fn pipeline(f: &Frame, _: &[f64; 5]) -> Result<Vec<RecordedDetection>, String> {
    Ok(if f.bgr[0] < 128 {
        vec![detection(5.0)]
    } else {
        vec![]
    })
}

#[test]
fn a_recording_replays_through_the_same_pipeline_frame_for_frame() {
    let dir = tempfile::tempdir().unwrap();
    session(dir.path());
    let rec = Recording::open(dir.path()).unwrap();
    assert_eq!(rec.frames.len(), 2);
    // The frames come back pixel for pixel (PNG is lossless).
    let back = visarm::record::replay::read_png(&dir.path().join(&rec.frames[0].frame)).unwrap();
    assert_eq!(back.bgr, frame(10).bgr);
    let s = rec.replay(pipeline).unwrap();
    assert_eq!((s.frames, s.frames_matching), (2, 2));
    // A pipeline that drifted by 3 px no longer matches the first frame.
    let drifted = |f: &Frame, q: &[f64; 5]| {
        pipeline(f, q).map(|mut d| {
            d.iter_mut().for_each(|d| d.pixel[0] += 3.0);
            d
        })
    };
    assert_eq!(rec.replay(drifted).unwrap().frames_matching, 1);
}

#[test]
fn a_directory_that_holds_a_recording_is_not_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    session(dir.path());
    assert!(matches!(
        Recorder::create(dir.path(), CONFIG),
        Err(visarm::record::RecordError::Exists { .. })
    ));
}

#[test]
fn a_truncated_line_is_named_with_its_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    session(dir.path());
    let path = dir.path().join("detections.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() - 10]).unwrap();
    let Err(ReplayError::BadLine { path: p, line, .. }) = Recording::open(dir.path()) else {
        panic!("expected a bad line")
    };
    assert!(p.ends_with("detections.jsonl"));
    assert_eq!(line, 2);
}

#[test]
fn a_missing_frame_is_named() {
    let dir = tempfile::tempdir().unwrap();
    session(dir.path());
    std::fs::remove_file(dir.path().join("frames/000002.png")).unwrap();
    let rec = Recording::open(dir.path()).unwrap();
    let Err(e @ ReplayError::BadFrame { .. }) = rec.replay(pipeline) else {
        panic!("expected a missing frame")
    };
    assert!(e.to_string().contains("000002.png"), "{e}");
    assert!(e.to_string().contains("missing"), "{e}");
}

#[test]
fn a_wrong_config_is_refused_with_its_location() {
    let dir = tempfile::tempdir().unwrap();
    session(dir.path());
    let path = dir.path().join("config.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("max_attempts = 3 "));
    std::fs::write(
        &path,
        text.replace("max_attempts = 3 ", "max_attempts = 0 "),
    )
    .unwrap();
    let Err(ReplayError::Config(e)) = Recording::open(dir.path()) else {
        panic!("expected a config error")
    };
    assert!(e.to_string().contains("config.toml:"), "{e}");
    assert!(e.to_string().contains("sort.max_attempts"), "{e}");
}

#[test]
fn a_directory_without_a_session_is_not_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    assert!(matches!(
        Recording::open(dir.path()),
        Err(ReplayError::NotARecording { .. })
    ));
}
