//! `visarm replay` tells a recorded session again: today's engine, driver and vision against
//! the recorded frames and serial replies; its actions are checked against `events.jsonl`, its
//! serial lines against `transcript.jsonl`, and the first divergence is named. A recording
//! damaged in any of its files is refused naming that file (exit 2).

use crate::support::{BIN, CONFIG, made_once};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A one-cube headless sort on the simulator, recorded once for the tests below (they only
/// read it: each edits a copy).
fn recorded() -> PathBuf {
    made_once("record-retell-session", |dir| {
        let out = Command::new(BIN)
            .args(["--config", CONFIG, "sort", "--sim", "--headless", "--json"])
            .args(["--seed", "3", "--cubes", "1", "--record"])
            .arg(dir.join("session"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
    })
    .join("session")
}

fn replay(session: &Path) -> Output {
    Command::new(BIN)
        .args(["replay", "--headless", "--json"])
        .arg(session)
        .output()
        .unwrap()
}

fn report(session: &Path) -> Value {
    let out = replay(session);
    assert!(out.status.success(), "{out:?}");
    serde_json::from_slice(&out.stdout).unwrap()
}

fn refused(session: &Path) -> String {
    let out = replay(session);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn edit(path: &Path, f: impl FnOnce(String) -> String) {
    let text = std::fs::read_to_string(path).unwrap();
    std::fs::write(path, f(text)).unwrap();
}

/// The session's files are shared by the tests below: each works on a copy.
fn copy_of(session: &Path, into: &Path) -> PathBuf {
    let to = into.join("copy");
    std::fs::create_dir_all(to.join("frames")).unwrap();
    for entry in walk(session) {
        let rel = entry.strip_prefix(session).unwrap();
        std::fs::copy(&entry, to.join(rel)).unwrap();
    }
    to
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files.extend(walk(&p));
        } else {
            files.push(p);
        }
    }
    files
}

#[test]
fn a_recorded_sort_is_told_again_action_for_action_and_line_for_line() {
    let session = recorded();
    let r = report(&session);
    let events = std::fs::read_to_string(session.join("events.jsonl")).unwrap();
    let transcript = std::fs::read_to_string(session.join("transcript.jsonl")).unwrap();
    assert_eq!(r["actions"], events.lines().count(), "{r}");
    assert_eq!(r["lines"], transcript.lines().count(), "{r}");
    assert!(r["actions"].as_u64().unwrap() > 10, "{r}");
    assert_eq!(r["actions_matching"], r["actions"], "{r}");
    assert_eq!(r["lines_matching"], r["lines"], "{r}");
    assert_eq!(r["frames_matching"], r["frames"], "{r}");
    assert!(r["first_divergence"].is_null(), "{r}");
}

#[test]
fn a_changed_serial_line_is_the_first_divergence() {
    let dir = tempfile::tempdir().unwrap();
    let session = copy_of(&recorded(), dir.path());
    let path = session.join("transcript.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    // The first SET the host sent, with its base angle changed.
    let (n, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains("\"tx\"") && l.contains("SET "))
        .unwrap();
    let changed = line.replacen("SET ", "SET 1", 1);
    edit(&path, |t| t.replacen(line, &changed, 1));
    let r = report(&session);
    let d = &r["first_divergence"];
    assert_eq!(d["file"], "transcript.jsonl", "{r}");
    assert_eq!(d["line"], n + 1, "{r}");
    assert_eq!(
        r["lines_matching"], n,
        "the lines before it still match: {r}"
    );
    assert!(
        r["actions_matching"].as_u64() < r["actions"].as_u64(),
        "the run cannot go on against a transcript that answers something else: {r}"
    );
}

#[test]
fn a_changed_outcome_in_the_events_is_the_first_divergence() {
    let dir = tempfile::tempdir().unwrap();
    let session = copy_of(&recorded(), dir.path());
    edit(&session.join("events.jsonl"), |t| {
        t.replacen("\"outcome\":\"waited\"", "\"outcome\":\"moved\"", 1)
    });
    let r = report(&session);
    assert_eq!(r["first_divergence"]["file"], "events.jsonl", "{r}");
    let line = r["first_divergence"]["line"].as_u64().unwrap();
    assert_eq!(r["actions_matching"].as_u64().unwrap(), line - 1, "{r}");
}

#[test]
fn a_recording_missing_any_of_its_files_is_refused_naming_it() {
    let session = recorded();
    for file in ["events.jsonl", "transcript.jsonl", "detections.jsonl"] {
        let copy = tempfile::tempdir().unwrap();
        let s = copy_of(&session, copy.path());
        std::fs::remove_file(s.join(file)).unwrap();
        let err = refused(&s);
        assert!(err.contains(file), "{file}: {err}");
    }
}

#[test]
fn a_damaged_line_in_any_file_is_refused_with_file_and_line() {
    let session = recorded();
    for file in ["events.jsonl", "transcript.jsonl", "detections.jsonl"] {
        let copy = tempfile::tempdir().unwrap();
        let s = copy_of(&session, copy.path());
        edit(&s.join(file), |t| {
            let mut lines: Vec<&str> = t.lines().collect();
            lines[0] = "{\"not\": \"a record\"}";
            lines.join("\n") + "\n"
        });
        let err = refused(&s);
        assert!(err.contains(&format!("{file}:1:")), "{file}: {err}");
    }
}

/// Puts something into a copied session before the test edits it.
type Plant = Box<dyn Fn(&Path)>;

#[test]
fn a_frame_named_outside_the_recording_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let session = recorded();
    let outside = dir.path().join("victim.png");
    std::fs::copy(session.join("frames/000001.png"), &outside).unwrap();
    let cases: [(&str, Plant); 3] = [
        ("..", Box::new(|_| {})),
        ("/", Box::new(|_| {})),
        (
            "frames/link.png",
            Box::new(move |s: &Path| {
                std::os::unix::fs::symlink(&outside, s.join("frames/link.png")).unwrap()
            }),
        ),
    ];
    for (name, plant) in cases {
        let copy = tempfile::tempdir().unwrap();
        let s = copy_of(&session, copy.path());
        plant(&s);
        let to = match name {
            ".." => "../victim.png".to_string(),
            "/" => dir.path().join("victim.png").display().to_string(),
            other => other.to_string(),
        };
        edit(&s.join("detections.jsonl"), |t| {
            t.replacen("frames/000001.png", &to, 1)
        });
        let err = refused(&s);
        assert!(err.contains("detections.jsonl:1:"), "{name}: {err}");
    }
}

#[test]
fn frames_without_detections_a_frame_of_another_size_and_impossible_joints_are_refused() {
    let session = recorded();

    let copy = tempfile::tempdir().unwrap();
    let s = copy_of(&session, copy.path());
    std::fs::write(s.join("detections.jsonl"), "").unwrap();
    let err = refused(&s);
    assert!(
        err.contains("detections.jsonl") && err.contains("frame(s)"),
        "{err}"
    );

    let copy = tempfile::tempdir().unwrap();
    let s = copy_of(&session, copy.path());
    let small = opencv::core::Mat::new_rows_cols_with_default(
        48,
        64,
        opencv::core::CV_8UC3,
        opencv::core::Scalar::all(90.0),
    )
    .unwrap();
    let png = s.join("frames/000001.png");
    opencv::imgcodecs::imwrite_def(png.to_str().unwrap(), &small).unwrap();
    let err = refused(&s);
    assert!(err.contains("000001.png") && err.contains("64x48"), "{err}");

    let copy = tempfile::tempdir().unwrap();
    let s = copy_of(&session, copy.path());
    edit(&s.join("detections.jsonl"), |t| {
        let v: Value = serde_json::from_str(t.lines().next().unwrap()).unwrap();
        let q = v["joints_deg"].to_string();
        t.replacen(&q, "[500.0,0.0,0.0,0.0,0.0]", 1)
    });
    let err = refused(&s);
    assert!(
        err.contains("detections.jsonl:1:") && err.contains("base at 500"),
        "{err}"
    );
}

#[test]
fn a_frame_named_again_is_refused_naming_both_lines() {
    // 2,000 lines naming one frame ran the pipeline 2,000 times (minutes); the recorder names
    // each frame once.
    let copy = tempfile::tempdir().unwrap();
    let s = copy_of(&recorded(), copy.path());
    edit(&s.join("detections.jsonl"), |t| {
        let first = t.lines().next().unwrap().to_string();
        (first + "\n").repeat(2000)
    });
    let err = refused(&s);
    assert!(
        err.contains("detections.jsonl:2:") && err.contains("named again (first on line 1)"),
        "{err}"
    );
}

#[test]
fn events_cut_at_a_whole_line_diverge_where_they_end() {
    // Lines cut off the end (or all of them) left every recorded action matching and no
    // divergence at all, though the transcript went on.
    let session = recorded();
    let events = std::fs::read_to_string(session.join("events.jsonl")).unwrap();
    let n = events.lines().count();
    for keep in [0, n / 2] {
        let copy = tempfile::tempdir().unwrap();
        let s = copy_of(&session, copy.path());
        let kept: String = events
            .lines()
            .take(keep)
            .map(|l| format!("{l}\n"))
            .collect();
        std::fs::write(s.join("events.jsonl"), kept).unwrap();
        let r = report(&s);
        assert_eq!(r["actions"], keep, "{r}");
        assert_eq!(r["actions_matching"], keep, "{r}");
        assert!(
            r["lines_matching"].as_u64() < r["lines"].as_u64(),
            "the transcript goes on: {r}"
        );
        let d = &r["first_divergence"];
        assert_eq!(d["file"], "events.jsonl", "kept {keep} of {n}: {r}");
        assert_eq!(d["line"], keep + 1, "{r}");
        assert!(
            d["recorded"].is_null(),
            "the recording has nothing more: {r}"
        );
    }
}

#[test]
fn a_recording_file_that_links_out_of_it_is_refused() {
    let session = recorded();
    for file in [
        "config.toml",
        "events.jsonl",
        "transcript.jsonl",
        "detections.jsonl",
    ] {
        let outside = tempfile::tempdir().unwrap();
        let elsewhere = outside.path().join(file);
        std::fs::copy(session.join(file), &elsewhere).unwrap();
        let copy = tempfile::tempdir().unwrap();
        let s = copy_of(&session, copy.path());
        std::fs::remove_file(s.join(file)).unwrap();
        std::os::unix::fs::symlink(&elsewhere, s.join(file)).unwrap();
        let err = refused(&s);
        assert!(
            err.contains(file) && err.contains("outside the recording"),
            "{file}: {err}"
        );
    }
}

#[test]
fn an_emptied_transcript_is_refused_naming_it() {
    let session = recorded();
    let copy = tempfile::tempdir().unwrap();
    let s = copy_of(&session, copy.path());
    std::fs::write(s.join("transcript.jsonl"), "").unwrap();
    let err = refused(&s);
    assert!(
        err.contains("transcript.jsonl") && err.contains("no serial line recorded"),
        "{err}"
    );
}
