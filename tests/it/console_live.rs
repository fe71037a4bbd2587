//! Live detections: between the sort run's looks, frames taken while the arm stands at a pose
//! are detected on a pipeline of their own and listed with robot millimetres; a frame from a
//! moving arm, or one that comes sooner than the rate allows, is not used.

use crate::support::{config, survey_frame_dir};
use serde_json::Value;
use visarm::servo::{BusEvent, Synced};
use visarm::tui::live_detect::LiveDetector;

/// The survey pose as the firmware reports it (servo angles; the default offsets are 0).
fn survey_servo(c: &visarm::config::Config) -> [i32; 6] {
    let q = c.poses.survey_deg;
    let map = visarm::servo::ServoMap::from_config(c);
    let mut servo = [0; 6];
    for (joint, deg) in visarm::joint::Joint::ALL.iter().zip(q.iter().chain([&0.0])) {
        let ch = usize::from(c.joints.get(*joint).channel);
        servo[ch] = map.servo_from_joint(*joint, *deg).round() as i32;
    }
    servo
}

fn standing_at(pose: [i32; 6]) -> BusEvent {
    BusEvent::Connected {
        pose,
        angles: pose.map(f64::from),
        how: Synced::Booted,
    }
}

#[test]
fn a_standing_arm_lists_every_cube_the_camera_sees_in_robot_millimetres() {
    let c = config();
    let dir = survey_frame_dir(11, 4);
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("truth.json")).unwrap())
            .unwrap();
    let mut frame = visarm::camera::read_image(
        &dir.path().join("frame.png"),
        visarm::camera::SizeRule::camera(&c.camera),
    )
    .unwrap();
    let mut live = LiveDetector::new(&c).unwrap().expect("on by default");

    // Nothing is known of the arm yet: no detections.
    frame.timestamp_ms = 1_000;
    assert!(live.on_frame(&frame).is_none());

    live.on_bus(&standing_at(survey_servo(&c)), 500);
    let view = live.on_frame(&frame).expect("due").unwrap();
    assert!(view.pose_from_frame, "{view:?}");
    let cubes = truth["cubes"].as_array().unwrap();
    assert_eq!(view.rows.len(), cubes.len(), "{view:?}");
    for cube in cubes {
        let want: Vec<f64> = serde_json::from_value(cube["robot_mm"].clone()).unwrap();
        assert!(
            view.rows.iter().any(|r| {
                r.color == cube["color"].as_str().unwrap()
                    && r.robot_mm
                        .is_some_and(|p| (p[0] - want[0]).hypot(p[1] - want[1]) < 3.0)
            }),
            "{} cube at {want:?} not in {view:?}",
            cube["color"]
        );
    }

    // The next frame comes sooner than live_detect_hz allows: not detected.
    frame.timestamp_ms += 1000 / u64::from(c.console.live_detect_hz) - 1;
    assert!(live.on_frame(&frame).is_none());

    // The arm moves: its frames have no joint angles to place cubes with.
    live.on_bus(
        &BusEvent::Sending {
            id: 1,
            index: 1,
            of: 2,
            line: "SET 0 0 0 0 0 0".into(),
        },
        2_000,
    );
    frame.timestamp_ms = 5_000;
    assert!(live.on_frame(&frame).is_none());

    // At rest again: a frame taken before the arm settled is still not used, a later one is.
    live.on_bus(
        &BusEvent::MoveDone {
            id: 1,
            pose: survey_servo(&c),
        },
        6_000,
    );
    frame.timestamp_ms = 5_500;
    assert!(live.on_frame(&frame).is_none());
    frame.timestamp_ms = 6_500;
    assert!(live.on_frame(&frame).is_some());
}

#[test]
fn a_rate_of_zero_turns_live_detection_off() {
    let mut c = config();
    c.console.live_detect_hz = 0;
    assert!(LiveDetector::new(&c).unwrap().is_none());
}

#[test]
fn the_sort_thread_tells_live_detections_between_looks() {
    use crossbeam_channel::unbounded;
    use std::sync::Arc;
    use std::sync::atomic::AtomicU64;
    use visarm::tui::sort_thread::{SortInput, SortNews, SortSetup, SortThread};
    let c = config();
    let dir = survey_frame_dir(11, 4);
    let mut frame = visarm::camera::read_image(
        &dir.path().join("frame.png"),
        visarm::camera::SizeRule::camera(&c.camera),
    )
    .unwrap();
    frame.timestamp_ms = 1_000;
    let (frames, frame_rx) = unbounded();
    let count = Arc::new(AtomicU64::new(0));
    let thread = SortThread::spawn(
        None,
        SortSetup {
            frames: frame_rx,
            demand: None,
            tick_ms: 200,
            frame_count: count.clone(),
            transcript: Arc::new(std::sync::Mutex::new(None)),
            recordings: dir.path().to_path_buf(),
            live: LiveDetector::new(&c).unwrap(),
            clock: Arc::new(|| 0),
            gauge: visarm::tui::gauge::GaugeWatch::new(&c),
        },
    )
    .unwrap();
    assert!(thread.send(SortInput::Bus(standing_at(survey_servo(&c)))));
    frames.send(frame).unwrap();
    loop {
        match thread.news().recv_timeout(crate::support::PATIENCE) {
            Ok(SortNews::Live(Ok(view))) => {
                assert_eq!(view.rows.len(), 4, "{view:?}");
                break;
            }
            Ok(SortNews::Live(Err(e))) => panic!("{e}"),
            Ok(_) => {}
            Err(e) => panic!("no live detections: {e}"),
        }
    }
    assert_eq!(count.load(std::sync::atomic::Ordering::Relaxed), 1);
}
