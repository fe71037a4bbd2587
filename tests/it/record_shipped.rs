//! The recording shipped in `recordings/`: today's pipeline reproduces its detections frame
//! for frame, the console can take it as its camera, and it stays small.

use crate::support::{BIN, CONFIG};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/recordings/sim-seed3-one-cube");
/// "A few MB at most" for everything under `recordings/`.
const MAX_BYTES: u64 = 5 * 1024 * 1024;

fn size(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let meta = e.metadata().unwrap();
            if meta.is_dir() {
                size(&e.path())
            } else {
                meta.len()
            }
        })
        .sum()
}

#[test]
fn the_shipped_session_replays_frame_for_frame() {
    let out = Command::new(BIN)
        .args(["replay", SHIPPED, "--headless", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // A survey, the grasp check at the lift pose, the last survey.
    assert_eq!(r["frames"], 3, "{r}");
    assert_eq!(r["frames_matching"], 3, "{r}");
    // Recorded when the grasp check moved to the lift pose (one move fewer than the trip back
    // to the survey pose) and poses were judged by the whole board; told again by today's
    // engine and driver: every action and every serial line of the session is reproduced.
    assert_eq!(r["actions"], 18, "{r}");
    assert_eq!(r["actions_matching"], r["actions"], "{r}");
    assert_eq!(r["lines_matching"], r["lines"], "{r}");
    assert!(r["first_divergence"].is_null(), "{r}");
    let events = std::fs::read_to_string(Path::new(SHIPPED).join("events.jsonl")).unwrap();
    assert!(events.contains("\"outcome\":\"held"), "{events}");
}

#[test]
fn the_shipped_session_is_a_camera_for_the_console() {
    let config = visarm::config::Config::load(Path::new(CONFIG)).unwrap();
    let mut source = visarm::camera::open_spec(SHIPPED, &config.camera, 100).unwrap();
    for _ in 0..4 {
        let f = source.next_frame(Duration::from_secs(1)).unwrap();
        assert_eq!(
            (f.width_px, f.height_px),
            (config.camera.width_px, config.camera.height_px)
        );
    }
}

#[test]
fn the_recordings_folder_stays_small() {
    let dir = Path::new(SHIPPED).parent().unwrap();
    let bytes = size(dir);
    assert!(bytes <= MAX_BYTES, "recordings/ holds {bytes} bytes");
}
