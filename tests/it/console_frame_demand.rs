//! The console's sort thread asks its camera for a frame at once while a look waits: the
//! camera is paced at the console's couple of frames a second, and a look that waited for the
//! next period cost a fast simulator seconds of arm time per frame. Nothing is asked while
//! nothing looks (live detection keeps the camera's own pace).

use crate::support::{PATIENCE, config};
use crossbeam_channel::unbounded;
use std::sync::Arc;
use std::sync::atomic::AtomicU64;
use std::time::{Duration, Instant};
use visarm::camera::demand::{DemandWait, Wake, frame_demand};
use visarm::camera::newest::{NewestThread, Running, Turn};
use visarm::tui::console_run::ConsoleRun;
use visarm::tui::sort_thread::{SortInput, SortSetup, SortThread};

/// A camera whose period is an hour: every frame it takes was asked for.
fn camera_of_asks(wait: DemandWait) -> NewestThread<Wake> {
    NewestThread::spawn("asked-camera", move |running: &Running| {
        match wait.wait_until(running, Instant::now() + Duration::from_secs(3600)) {
            Wake::Stopped => Turn::Done,
            wake => Turn::Item(wake),
        }
    })
    .unwrap()
}

#[test]
fn a_look_that_waits_asks_the_camera_and_an_idle_run_does_not() {
    let c = config();
    let (demand, wait) = frame_demand();
    let camera = camera_of_asks(wait);
    let (_frames, frame_rx) = unbounded();
    let link = ConsoleRun::new(&c, Arc::new(|| 0)).unwrap();
    let thread = SortThread::spawn(
        Some(link),
        SortSetup {
            frames: frame_rx,
            demand: Some(demand),
            tick_ms: 50,
            frame_count: Arc::new(AtomicU64::new(0)),
            transcript: Arc::new(std::sync::Mutex::new(None)),
            recordings: std::env::temp_dir(),
            live: None,
            clock: Arc::new(|| 0),
            gauge: visarm::tui::gauge::GaugeWatch::new(&c),
        },
    )
    .unwrap();
    // Several ticks with nothing to look at: no ask.
    assert!(
        camera
            .items()
            .recv_timeout(Duration::from_millis(400))
            .is_err(),
        "an idle run asked for a frame"
    );
    // An empty-board registration waits for the next frame: it asks at once.
    assert!(thread.send(SortInput::Register(c.poses.survey_deg)));
    assert_eq!(camera.items().recv_timeout(PATIENCE), Ok(Wake::Asked));
}
