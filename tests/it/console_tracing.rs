//! The console's `tracing` subscriber: an event of another thread (here a camera thread that
//! ends) reaches the console's event queue as a log line, and nothing else is needed for it to
//! show in the Log panel and the file.

use std::time::{Duration, Instant};
use visarm::camera::newest::{NewestThread, Turn};
use visarm::tui::Event;
use visarm::tui::log::Level;

#[test]
fn a_camera_thread_s_event_becomes_a_console_log_line() {
    let (tx, rx) = crossbeam_channel::unbounded::<Event>();
    assert!(visarm::tui::log_layer::install(tx), "no subscriber before");
    let mut left = 2;
    let mut thread = NewestThread::spawn("test-camera", move |_| {
        left -= 1;
        if left > 0 {
            Turn::Item(left)
        } else {
            Turn::Done
        }
    })
    .unwrap();
    thread.stop();
    let give_up = Instant::now() + Duration::from_secs(30);
    let line = loop {
        let left = give_up.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(Event::Log(lines)) => {
                if let Some(l) = lines.into_iter().find(|(_, t)| t.contains("test-camera")) {
                    break l;
                }
            }
            Ok(_) => {}
            Err(e) => panic!("no log line from the camera thread: {e}"),
        }
    };
    assert_eq!(line.0, Level::Detail);
    assert!(
        line.1.starts_with("camera::newest: test-camera ended"),
        "{line:?}"
    );
}
