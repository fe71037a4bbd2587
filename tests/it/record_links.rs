//! A recording is written only into a new directory or an empty one, every file created new:
//! planted links, old sessions and files outside the folder are never written.

use std::os::unix::fs::symlink;
use std::path::Path;
use std::process::Command;
use visarm::camera::Frame;
use visarm::record::{RecordError, Recorder};

const CONFIG: &str = include_str!("../../config/visarm.toml");
const BIN: &str = env!("CARGO_BIN_EXE_visarm");
const CONFIG_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/visarm.toml");

fn frame() -> Frame {
    Frame {
        width_px: 8,
        height_px: 6,
        bgr: vec![90; 8 * 6 * 3],
        seq: 0,
        timestamp_ms: 0,
    }
}

fn victim(dir: &Path, name: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, "the operator's file").unwrap();
    path
}

fn untouched(path: &Path) {
    assert_eq!(
        std::fs::read_to_string(path).unwrap(),
        "the operator's file"
    );
}

#[test]
fn a_new_directory_is_created_with_its_parents() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("recordings/2024-01-01T00-00-00Z");
    let mut r = Recorder::create(&dir, CONFIG).unwrap();
    r.frame(&frame(), [0.0; 5], vec![]).unwrap();
    assert!(dir.join("frames/000001.png").is_file());
    assert_eq!(
        std::fs::read_to_string(dir.join("config.toml")).unwrap(),
        CONFIG
    );
}

#[test]
fn an_empty_directory_is_used() {
    let tmp = tempfile::tempdir().unwrap();
    Recorder::create(tmp.path(), CONFIG).unwrap();
    assert!(tmp.path().join("detections.jsonl").is_file());
}

#[test]
fn a_folder_with_old_files_but_no_config_is_refused_and_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let old = victim(tmp.path(), "detections.jsonl");
    let err = Recorder::create(tmp.path(), CONFIG).unwrap_err();
    assert!(
        matches!(err, RecordError::NotEmpty { entries: 1, .. }),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("new directory or an empty one"),
        "{err}"
    );
    untouched(&old);
    assert!(!tmp.path().join("config.toml").exists());
}

#[test]
fn planted_links_in_the_folder_are_refused_and_never_followed() {
    let tmp = tempfile::tempdir().unwrap();
    let outside = tmp.path().join("outside");
    std::fs::create_dir(&outside).unwrap();
    let target = victim(&outside, "victim.jsonl");
    let dir = tmp.path().join("rec");
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    symlink(&target, dir.join("events.jsonl")).unwrap();
    symlink(&target, dir.join("frames/000001.png")).unwrap();
    assert!(matches!(
        Recorder::create(&dir, CONFIG),
        Err(RecordError::NotEmpty { .. })
    ));
    untouched(&target);
}

#[test]
fn a_dangling_config_link_is_refused_and_its_target_not_created() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    std::fs::create_dir(&dir).unwrap();
    let nowhere = tmp.path().join("created-through-the-link.toml");
    symlink(&nowhere, dir.join("config.toml")).unwrap();
    assert!(matches!(
        Recorder::create(&dir, CONFIG),
        Err(RecordError::Exists { .. })
    ));
    assert!(!nowhere.exists());
}

#[test]
fn a_link_to_an_empty_folder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let real = tmp.path().join("real");
    std::fs::create_dir(&real).unwrap();
    let link = tmp.path().join("link");
    symlink(&real, &link).unwrap();
    let err = Recorder::create(&link, CONFIG).unwrap_err();
    assert!(matches!(err, RecordError::Link { .. }), "{err:?}");
    assert_eq!(std::fs::read_dir(&real).unwrap().count(), 0);
}

#[test]
fn a_link_named_with_a_trailing_slash_is_refused_too() {
    // `rec/` is looked up through the link `rec`; the name itself is a link all the same.
    let tmp = tempfile::tempdir().unwrap();
    let real = tmp.path().join("real");
    std::fs::create_dir(&real).unwrap();
    symlink(&real, tmp.path().join("link")).unwrap();
    let slashed = tmp.path().join("link/");
    let err = Recorder::create(&slashed, CONFIG).unwrap_err();
    assert!(matches!(err, RecordError::Link { .. }), "{err:?}");
    assert_eq!(std::fs::read_dir(&real).unwrap().count(), 0);
    let dangling = tmp.path().join("dangling");
    symlink(tmp.path().join("nowhere"), &dangling).unwrap();
    let err = Recorder::create(&tmp.path().join("dangling/"), CONFIG).unwrap_err();
    assert!(matches!(err, RecordError::Link { .. }), "{err:?}");
    assert!(!tmp.path().join("nowhere").exists());
}

#[test]
fn a_file_in_its_place_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let file = victim(tmp.path(), "rec");
    let err = Recorder::create(&file, CONFIG).unwrap_err();
    assert!(matches!(err, RecordError::NotADirectory { .. }), "{err:?}");
    assert!(err.to_string().contains("a file, not a directory"), "{err}");
    untouched(&file);
}

#[test]
fn a_link_planted_where_the_next_frame_goes_is_not_written_through() {
    let tmp = tempfile::tempdir().unwrap();
    let target = victim(tmp.path(), "victim.png");
    let dir = tmp.path().join("rec");
    let mut r = Recorder::create(&dir, CONFIG).unwrap();
    symlink(&target, dir.join("frames/000001.png")).unwrap();
    let err = r.frame(&frame(), [0.0; 5], vec![]).unwrap_err();
    let RecordError::Io { path, source } = &err else {
        panic!("expected an I/O error naming the frame, got {err:?}");
    };
    assert!(path.ends_with("frames/000001.png"), "{err}");
    assert_eq!(source.kind(), std::io::ErrorKind::AlreadyExists);
    untouched(&target);
}

#[test]
fn sort_record_into_a_planted_folder_exits_2_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let target = victim(tmp.path(), "victim.jsonl");
    let dir = tmp.path().join("rec");
    std::fs::create_dir(&dir).unwrap();
    symlink(&target, dir.join("events.jsonl")).unwrap();
    let out = Command::new(BIN)
        .args([
            "--config",
            CONFIG_PATH,
            "sort",
            "--sim",
            "--headless",
            "--cubes",
            "1",
        ])
        .arg("--record")
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains(&dir.display().to_string()), "{stderr}");
    assert!(stderr.contains("is not empty"), "{stderr}");
    untouched(&target);
}
