//! The sort run's failures keep their cause: the rig's eyes on frames they cannot use, and the
//! outcomes the headless runner and the live run make of them, matched on their typed variants
//! (the text an operator reads is checked where it is shown).

use crate::support::config;
use std::error::Error;
use visarm::camera::{CameraError, Frame};
use visarm::servo::BusError;
use visarm::sort::eyes::VisionEyes;
use visarm::sort::interpret::{self, MoveResult};
use visarm::sort::{ActionError, FrameError, GraspExpectation, LookError, Outcome, Perception};
use visarm::vision::VisionError;

/// A black frame of the camera's size: no board to be found in it.
fn black(config: &visarm::config::Config) -> Frame {
    let (w, h) = (config.camera.width_px, config.camera.height_px);
    Frame {
        width_px: w,
        height_px: h,
        bgr: vec![0; w as usize * h as usize * 3],
        seq: 0,
        timestamp_ms: 0,
    }
}

/// A frame whose bytes do not fill its size: the vision code refuses it.
fn torn() -> Frame {
    Frame {
        width_px: 4,
        height_px: 4,
        bgr: vec![0; 5],
        seq: 0,
        timestamp_ms: 0,
    }
}

fn expectation(config: &visarm::config::Config) -> GraspExpectation {
    GraspExpectation {
        color: "red".into(),
        joints_deg: config.poses.survey_deg,
        board: Vec::new(),
    }
}

#[test]
fn a_survey_without_the_board_fails_with_the_registrations_reason_as_data() {
    let config = config();
    let mut eyes = VisionEyes::new(&config).unwrap();
    let outcome = interpret::looked(&mut eyes, Ok(&black(&config)), &config.poses.survey_deg);
    let Outcome::LookFailed(LookError::BoardNotFound { reason }) = &outcome else {
        panic!("{outcome:?}");
    };
    // The first survey has nothing to fall back on, and says so.
    assert!(
        reason.contains("no earlier board pose to fall back on"),
        "{reason}"
    );
    assert_eq!(outcome.to_string(), format!("survey failed: {reason}"));
}

#[test]
fn a_frame_the_vision_code_refuses_keeps_the_vision_error_as_the_cause() {
    let config = config();
    let mut eyes = VisionEyes::new(&config).unwrap();
    let q = config.poses.survey_deg;
    let Err(look) = eyes.survey(&torn(), &q) else {
        panic!("a torn frame was surveyed");
    };
    let LookError::Vision(e) = &look else {
        panic!("{look:?}");
    };
    assert!(matches!(**e, VisionError::Frame(_)), "{e:?}");
    let source = look.source().map(|s| s.to_string());
    assert_eq!(source, Some(e.to_string()));

    // The grasp check on it fails the action, the look kept inside.
    let outcome = interpret::checked(&mut eyes, Ok(&torn()), &q, &expectation(&config));
    let Outcome::Failed {
        error: error @ ActionError::GraspCheck(LookError::Vision(_)),
        pose_known: true,
    } = &outcome
    else {
        panic!("{outcome:?}");
    };
    let text = error.to_string();
    assert!(text.starts_with("grasp check: frame: 5 bytes"), "{text}");
    assert_eq!(text.matches("grasp check").count(), 1, "{text}");
    let inner = error
        .source()
        .and_then(Error::source)
        .map(|s| s.to_string());
    assert_eq!(inner, Some(e.to_string()));
}

#[test]
fn no_frame_for_a_look_keeps_the_cameras_error() {
    let config = config();
    let mut eyes = VisionEyes::new(&config).unwrap();
    let q = config.poses.survey_deg;
    let timeout = || Err(FrameError::Camera(CameraError::Timeout));
    let look = interpret::looked(&mut eyes, timeout(), &q);
    assert_eq!(
        look,
        Outcome::LookFailed(LookError::Frame(FrameError::Camera(CameraError::Timeout)))
    );
    let check = interpret::checked(&mut eyes, timeout(), &q, &expectation(&config));
    let Outcome::Failed {
        error: ActionError::GraspCheck(LookError::Frame(FrameError::Camera(CameraError::Timeout))),
        ..
    } = &check
    else {
        panic!("{check:?}");
    };
    assert_eq!(
        check.to_string(),
        "failed: grasp check: no camera frame arrived in time"
    );
    let align = visarm::sort::AlignExpectation {
        color: "red".into(),
        joints_deg: q,
        yaw_deg: 0.0,
        cube_in_jaws_mm: [0.0, 0.0, 0.0],
        others_mm: Vec::new(),
    };
    let aligned = interpret::aligned(&mut eyes, timeout(), &align);
    assert!(
        matches!(
            &aligned,
            Outcome::AlignFailed(LookError::Frame(FrameError::Camera(CameraError::Timeout)))
        ),
        "{aligned:?}"
    );
}

#[test]
fn an_empty_board_registration_that_finds_nothing_says_how_many_corners() {
    let config = config();
    let mut eyes = VisionEyes::new(&config).unwrap();
    let found = eyes.register_empty(&black(&config), &config.poses.survey_deg);
    let Err(
        missed @ LookError::EmptyBoardNotFound {
            reason,
            corners_found,
        },
    ) = &found
    else {
        panic!("{found:?}");
    };
    assert_eq!(*corners_found, 0);
    let text = missed.to_string();
    assert!(text.starts_with("board not found: "), "{text}");
    assert!(
        text.contains(reason.as_str()) && text.ends_with("(0 corners)"),
        "{text}"
    );
}

#[test]
fn a_bus_error_in_a_move_is_kept_whole() {
    let error = BusError::TimedOut {
        waiting_for: "READY",
        after_ms: 4000,
    };
    let outcome = interpret::moved(MoveResult::Failed {
        error: error.clone(),
        pose_known: false,
    });
    let Outcome::Failed {
        error: failed @ ActionError::Bus(BusError::TimedOut { after_ms: 4000, .. }),
        pose_known: false,
    } = &outcome
    else {
        panic!("{outcome:?}");
    };
    let cause = failed
        .source()
        .and_then(|s| s.downcast_ref::<BusError>())
        .map(BusError::kind);
    assert_eq!(cause, Some("timed_out"));
    assert_eq!(outcome.to_string(), format!("failed: {error}"));
}
