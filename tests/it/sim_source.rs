//! The simulated camera source: frames at the configured rate, newest wins, stoppable.

use crate::support::*;
use opencv::prelude::*;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use visarm::camera::{CameraError, FrameSource};
use visarm::sim::camera::{SimScene, SimSource};
use visarm::sim::render::Renderer;
use visarm::sim::world::World;

#[test]
fn streams_numbered_frames_of_the_current_scene_and_stops() {
    let config = config();
    let sim = sim(&config);
    let world = World::generate(&config, &sim, 2, 1).unwrap();
    let arm = settled(&config, &sim, &config.poses.survey_deg, 1);
    let scene = Arc::new(Mutex::new(SimScene {
        world,
        arm,
        time_ms: 1234,
    }));
    let renderer = Arc::new(Renderer::new(&config).unwrap());
    let mut source = SimSource::spawn(renderer, scene.clone(), sim.render.clone(), 200, 5).unwrap();
    let first = source.next_frame(Duration::from_secs(30)).unwrap();
    assert_eq!((first.width_px, first.height_px), (1280, 720));
    assert_eq!(first.timestamp_ms, 1234);
    // Fall behind: only the newest frame is kept, so the sequence jumps.
    while source.rendered() < first.seq + 4 {
        std::thread::sleep(Duration::from_millis(20));
    }
    scene.lock().unwrap().time_ms = 5678;
    let later = source.next_frame(Duration::from_secs(30)).unwrap();
    assert!(
        later.seq >= first.seq + 3,
        "frames {} then {}",
        first.seq,
        later.seq
    );
    // Frames rendered after the change carry the new scene.
    let mut seq = later.seq;
    let mut updated = false;
    for _ in 0..4 {
        let f = source.next_frame(Duration::from_secs(30)).unwrap();
        assert!(f.seq > seq);
        seq = f.seq;
        if f.timestamp_ms == 5678 {
            updated = true;
            break;
        }
    }
    assert!(updated);
    assert_eq!(first.to_mat().unwrap().cols(), 1280);
    source.stop();
    // Drain what was left; then the source reports it has stopped.
    while source.next_frame(Duration::from_millis(10)).is_ok() {}
    assert_eq!(
        source.next_frame(Duration::from_millis(10)).unwrap_err(),
        CameraError::Closed
    );
}
