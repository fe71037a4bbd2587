//! A frame source on its own thread for the console: frames stamped on the consumer's clock,
//! a folder that repeats for a still camera, and the end of a source reported once.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use visarm::camera::feed::{CameraFeed, Clock};
use visarm::camera::folder::FolderSource;
use visarm::camera::{CameraError, FrameSource};

const PATIENCE: Duration = Duration::from_secs(30);

/// Two tiny images, `a.png` (black) and `b.png` (white).
fn folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (name, value) in [("a.png", 0.0), ("b.png", 255.0)] {
        let m = opencv::core::Mat::new_rows_cols_with_default(
            4,
            6,
            opencv::core::CV_8UC3,
            opencv::core::Scalar::all(value),
        )
        .unwrap();
        let path = dir.path().join(name);
        opencv::imgcodecs::imwrite_def(path.to_str().unwrap(), &m).unwrap();
    }
    dir
}

fn fixed_clock(ms: Arc<AtomicU64>) -> Clock {
    Arc::new(move || ms.load(Ordering::Relaxed))
}

#[test]
fn a_repeating_folder_starts_over_and_numbers_on() {
    let dir = folder();
    let mut source = FolderSource::open(dir.path(), 100).unwrap().repeating();
    let seen: Vec<(u8, u64)> = (0..5)
        .map(|_| {
            let f = source.next_frame(Duration::ZERO).unwrap();
            (f.bgr[0], f.seq)
        })
        .collect();
    assert_eq!(seen, [(0, 0), (255, 1), (0, 2), (255, 3), (0, 4)]);
}

#[test]
fn frames_carry_the_consumers_clock_and_the_end_is_reported() {
    let dir = folder();
    let now = Arc::new(AtomicU64::new(123_456));
    let source = FolderSource::open(dir.path(), 100).unwrap();
    let feed = CameraFeed::spawn(
        Box::new(source),
        Duration::from_millis(1),
        fixed_clock(now.clone()),
    )
    .unwrap();
    let first = feed.frames().recv_timeout(PATIENCE).unwrap();
    assert_eq!(
        first.timestamp_ms, 123_456,
        "stamped on the consumer's clock"
    );
    // Two images and no repeat: the source closes, once.
    let end = feed.ended().recv_timeout(PATIENCE).unwrap();
    assert_eq!(end, CameraError::Closed);
}

/// Counts the frames it made; each is a 1x1 frame numbered from 0.
struct Counting(Arc<AtomicU64>);

impl FrameSource for Counting {
    fn next_frame(&mut self, _timeout: Duration) -> Result<visarm::camera::Frame, CameraError> {
        let seq = self.0.fetch_add(1, Ordering::SeqCst);
        Ok(visarm::camera::Frame {
            width_px: 1,
            height_px: 1,
            bgr: vec![0; 3],
            seq,
            timestamp_ms: 0,
        })
    }
}

#[test]
fn the_newest_frame_wins_when_nobody_reads() {
    let made = Arc::new(AtomicU64::new(0));
    let feed = CameraFeed::spawn(
        Box::new(Counting(made.clone())),
        Duration::from_millis(1),
        fixed_clock(Arc::new(AtomicU64::new(0))),
    )
    .unwrap();
    // Nobody reads while the source makes ten frames.
    let deadline = std::time::Instant::now() + PATIENCE;
    while made.load(Ordering::SeqCst) < 10 {
        assert!(
            std::time::Instant::now() < deadline,
            "the feed made no frames"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(feed.frames().len() <= 1, "one frame kept, not a queue");
    // Frame 9 was made, so frame 8 was already sent: nothing older can be waiting.
    let f = feed.frames().recv_timeout(PATIENCE).unwrap();
    assert!(f.seq >= 8, "got frame {}, an old one", f.seq);
}
