//! Unit tests of `update`: keys and bus events in, state and effects out, no I/O.

use super::event::{Effect, Event, Signal};
use super::save_diff::DiffLine;
use super::state::{App, BackendKind, LinkStatus, Mode, Prompt};
use super::update::update;
use crate::config::Config;
use crate::joint::Joint;
use crate::servo::{BusCommand, BusEvent, Refusal, Target};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use std::path::PathBuf;

fn app_with(config: Config) -> App {
    App::new(
        config,
        PathBuf::from("config/visarm.toml"),
        BackendKind::Sim { time_scale: 1.0 },
        0,
    )
}

fn app() -> App {
    app_with(crate::config::shipped())
}

fn connected(pose: [i32; 6]) -> App {
    let mut a = app();
    connect(&mut a, pose);
    a
}

fn connect(a: &mut App, pose: [i32; 6]) {
    let effects = update(
        a,
        Event::Bus(BusEvent::Connected {
            pose,
            angles: pose.map(f64::from),
            how: crate::servo::Synced::Booted,
        }),
    );
    assert!(effects.is_empty(), "nothing is sent on connect");
}

fn key(c: char) -> Event {
    Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
}

fn code(code: KeyCode) -> Event {
    Event::Key(KeyEvent::new(code, KeyModifiers::NONE))
}

fn ctrl(c: char) -> Event {
    Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::CONTROL))
}

fn last_log(a: &App) -> String {
    a.log.last().map(|e| e.text.clone()).unwrap_or_default()
}

/// The one move an effect list holds.
fn the_move(effects: &[Effect]) -> (u64, Target) {
    let moves: Vec<(u64, Target)> = effects
        .iter()
        .filter_map(|e| match e {
            Effect::Bus(BusCommand::Move { id, target }) => Some((*id, *target)),
            _ => None,
        })
        .collect();
    assert_eq!(moves.len(), 1, "{effects:?}");
    moves[0]
}

fn has_quit(effects: &[Effect]) -> bool {
    effects.iter().any(|e| matches!(e, Effect::Quit))
}

#[test]
fn nothing_is_sent_before_the_bus_is_connected() {
    let mut a = app();
    assert_eq!(a.link, LinkStatus::Connecting);
    assert!(update(&mut a, key('l')).is_empty());
    assert!(
        last_log(&a).contains("still connecting"),
        "{}",
        last_log(&a)
    );
    assert!(update(&mut a, key('H')).is_empty());
}

#[test]
fn connect_takes_the_commanded_angles_from_the_pose() {
    let a = connected([10, -5, 0, 0, 0, 20]);
    assert_eq!(a.link, LinkStatus::Ready);
    assert_eq!(a.commanded_deg, [10.0, -5.0, 0.0, 0.0, 0.0, 20.0]);
}

#[test]
fn one_key_press_is_one_jog_step_of_the_selected_joint() {
    let mut a = connected([0; 6]);
    update(&mut a, key('2'));
    assert_eq!(a.selected, Joint::Shoulder);
    let (_, t) = the_move(&update(&mut a, key('l')));
    assert_eq!(t.joints_deg, [0.0, 1.0, 0.0, 0.0, 0.0]);
    assert_eq!(t.gripper_deg, Some(0.0));
    let (_, t) = the_move(&update(&mut a, code(KeyCode::Left)));
    assert_eq!(t.joints_deg[1], 0.0);
    assert!(a.is_moving());
}

#[test]
fn step_keys_walk_the_configured_steps_and_stop_at_the_ends() {
    let mut a = connected([0; 6]);
    assert_eq!(a.jog_step_deg(), 1.0);
    update(&mut a, key(']'));
    assert_eq!((a.jog_step_deg(), a.cartesian_step_mm()), (2.0, 5.0));
    for _ in 0..10 {
        update(&mut a, key(']'));
    }
    assert_eq!(a.jog_step_deg(), 10.0);
    for _ in 0..10 {
        update(&mut a, key('['));
    }
    assert_eq!(a.jog_step_deg(), 0.5);
}

#[test]
fn a_jog_past_a_soft_limit_is_refused_and_explained() {
    let mut a = connected([0, 80, 0, 0, 0, 0]);
    update(&mut a, key('2'));
    let effects = update(&mut a, key('l'));
    assert!(effects.is_empty(), "{effects:?}");
    let text = last_log(&a);
    assert!(
        text.contains("shoulder 81.0 deg is outside its soft limits -80..80"),
        "{text}"
    );
    assert_eq!(a.commanded_deg[1], 80.0, "the command did not change");
}

#[test]
fn tuning_changes_the_offset_and_re_moves_to_the_same_joint_angles() {
    let mut a = connected([10, 0, 0, 0, 0, 0]);
    update(&mut a, key('o'));
    assert_eq!(a.mode, Mode::Tune);
    let effects = update(&mut a, key('l'));
    let (_, t) = the_move(&effects);
    assert_eq!(a.offset_deg(Joint::Base), 0.5);
    assert_eq!(a.commanded_deg[0], 10.0, "the joint angle stays");
    assert_eq!(t.joints_deg[0], 10.0);
    // The gate gets the new offset before the re-move is planned (the servo then gets 10.5).
    assert!(
        matches!(effects.first(), Some(Effect::Retune)),
        "{effects:?}"
    );
    assert_eq!(a.servo_for(Joint::Base, 10.0), 10.5);
    assert!(a.has_unsaved());
    update(&mut a, key(']'));
    update(&mut a, code(KeyCode::Left));
    assert_eq!(a.offset_deg(Joint::Base), -0.5, "offset step 1.0 after ]");
}

#[test]
fn a_reversed_joint_turns_its_servo_the_other_way() {
    let mut config = crate::config::shipped();
    config.joints.base.direction = -1;
    let mut a = app_with(config);
    connect(&mut a, [-10, 0, 0, 0, 0, 0]);
    assert_eq!(a.commanded_deg[0], 10.0);
    update(&mut a, key('o'));
    update(&mut a, key(']'));
    let (_, t) = the_move(&update(&mut a, key('l')));
    // servo = -q + offset: 1.0 offset with q = 10 is servo -9.
    assert_eq!(a.offset_deg(Joint::Base), 1.0);
    assert_eq!(t.joints_deg[0], 10.0);
    assert_eq!(a.servo_for(Joint::Base, 10.0), -9.0);
}

#[test]
fn an_offset_beyond_the_config_range_is_refused() {
    let mut config = crate::config::shipped();
    config.joints.elbow.offset_deg = 44.5;
    let mut a = app_with(config);
    connect(&mut a, [0, 0, 45, 0, 0, 0]);
    update(&mut a, key('3'));
    update(&mut a, key('o'));
    update(&mut a, key(']'));
    assert!(update(&mut a, key('l')).is_empty());
    assert_eq!(a.offset_deg(Joint::Elbow), 44.5);
    assert!(
        last_log(&a).contains("outside the allowed range"),
        "{}",
        last_log(&a)
    );
}

#[test]
fn the_soft_stop_latches_blocks_moves_and_releases() {
    let mut a = connected([0; 6]);
    let effects = update(&mut a, code(KeyCode::Char(' ')));
    assert!(
        matches!(effects.as_slice(), [Effect::SoftStop]),
        "{effects:?}"
    );
    assert!(a.stop_latched);
    assert!(update(&mut a, key('l')).is_empty());
    assert!(last_log(&a).contains("latched"), "{}", last_log(&a));
    // The release opens the bus thread's latch (in command order, behind any held move).
    let effects = update(&mut a, code(KeyCode::Char(' ')));
    assert!(
        matches!(effects.as_slice(), [Effect::Bus(BusCommand::Release)]),
        "{effects:?}"
    );
    assert!(!a.stop_latched);
    the_move(&update(&mut a, key('l')));
}

#[test]
fn a_stop_mid_move_takes_the_commanded_angles_back_from_the_pose() {
    let mut a = connected([0; 6]);
    let (id, _) = the_move(&update(&mut a, key('S')));
    assert_eq!(a.commanded_deg[..5], a.config.poses.survey_deg);
    update(&mut a, code(KeyCode::Char(' ')));
    update(
        &mut a,
        Event::Bus(BusEvent::Stopped {
            id,
            pose: [-1, 6, 15, 18, -2, 0],
        }),
    );
    assert_eq!(a.commanded_deg, [-1.0, 6.0, 15.0, 18.0, -2.0, 0.0]);
    assert!(!a.is_moving());
}

#[test]
fn quit_asks_when_offsets_are_unsaved_and_y_confirms() {
    let mut a = connected([0; 6]);
    update(&mut a, key('o'));
    let (id, _) = the_move(&update(&mut a, key('l')));
    update(
        &mut a,
        Event::Bus(BusEvent::MoveDone {
            id,
            pose: [1, 0, 0, 0, 0, 0],
        }),
    );
    assert!(update(&mut a, key('q')).is_empty());
    let Some(Prompt::Quit { reason }) = &a.prompt else {
        panic!("expected the quit question, got {:?}", a.prompt)
    };
    assert!(reason.contains("1 offset(s) are not saved"), "{reason}");
    assert!(
        update(&mut a, key('n')).is_empty(),
        "any other key declines"
    );
    assert!(!a.quit && a.prompt.is_none());
    update(&mut a, key('q'));
    assert!(has_quit(&update(&mut a, key('y'))));
    assert!(a.quit);
}

#[test]
fn quit_asks_while_moving_and_not_when_idle() {
    let mut a = connected([0; 6]);
    the_move(&update(&mut a, key('l')));
    update(&mut a, key('q'));
    assert!(matches!(&a.prompt, Some(Prompt::Quit { reason }) if reason.contains("moving")));
    update(&mut a, key('n'));
    let mut idle = connected([0; 6]);
    let effects = update(&mut idle, key('q'));
    assert!(has_quit(&effects) && matches!(effects[0], Effect::SoftStop));
}

#[test]
fn space_stops_the_arm_with_a_question_or_the_help_open() {
    // Quit asked while the arm moves: Space puts the question away and latches the stop (it
    // answered "no" and nothing stopped: the run went on picking).
    let mut a = connected([0; 6]);
    the_move(&update(&mut a, key('l')));
    update(&mut a, key('q'));
    assert!(a.prompt.is_some());
    let effects = update(&mut a, key(' '));
    assert!(a.stop_latched && a.prompt.is_none() && !a.quit);
    assert!(
        effects.iter().any(|e| matches!(e, Effect::SoftStop)),
        "{effects:?}"
    );
    assert!(!has_quit(&effects));
    // Latched already: Space behind a question never releases it.
    update(&mut a, key('q'));
    let effects = update(&mut a, key(' '));
    assert!(a.stop_latched && a.prompt.is_none(), "{effects:?}");
    assert!(
        !effects
            .iter()
            .any(|e| matches!(e, Effect::Bus(BusCommand::Release))),
        "{effects:?}"
    );
    // The help overlay too.
    let mut b = connected([0; 6]);
    update(&mut b, key('?'));
    assert!(b.help);
    let effects = update(&mut b, key(' '));
    assert!(b.stop_latched && !b.help);
    assert!(
        effects.iter().any(|e| matches!(e, Effect::SoftStop)),
        "{effects:?}"
    );
}

#[test]
fn ctrl_c_and_signals_stop_and_quit_even_with_a_question_open() {
    let mut a = connected([0; 6]);
    update(&mut a, key('o'));
    update(&mut a, key('l'));
    update(&mut a, key('q'));
    assert!(a.prompt.is_some());
    let effects = update(&mut a, ctrl('c'));
    assert!(
        matches!(effects.as_slice(), [Effect::SoftStop, Effect::Quit]),
        "{effects:?}"
    );
    for s in [Signal::HangUp, Signal::Terminate] {
        let mut b = connected([0; 6]);
        let effects = update(&mut b, Event::Signal(s));
        assert!(
            matches!(effects.as_slice(), [Effect::SoftStop, Effect::Quit]),
            "{effects:?}"
        );
        assert!(b.quit);
    }
}

#[test]
fn saving_shows_the_diff_then_writes_on_y() {
    let mut a = connected([0; 6]);
    assert!(update(&mut a, ctrl('s')).is_empty(), "nothing to save yet");
    update(&mut a, key('o'));
    update(&mut a, key('l'));
    let effects = update(&mut a, ctrl('s'));
    let [Effect::PrepareSave(offsets)] = effects.as_slice() else {
        panic!("{effects:?}")
    };
    assert_eq!(offsets, &vec![(Joint::Base, 0.5)]);
    let diff = vec![DiffLine {
        line: 17,
        table: Some("[joints.base]".into()),
        old: "offset_deg = 0.0".into(),
        new: "offset_deg = 0.50".into(),
    }];
    update(
        &mut a,
        Event::SaveDiff {
            offsets: offsets.clone(),
            diff: Ok(diff),
        },
    );
    assert!(matches!(a.prompt, Some(Prompt::Save { .. })));
    let effects = update(&mut a, key('y'));
    let [Effect::Save(to_save)] = effects.as_slice() else {
        panic!("{effects:?}")
    };
    update(
        &mut a,
        Event::Saved {
            offsets: to_save.clone(),
            result: Ok("config/visarm.toml.bak".into()),
        },
    );
    assert!(!a.has_unsaved());
    assert!(last_log(&a).contains("visarm.toml.bak"), "{}", last_log(&a));
}

#[test]
fn a_declined_or_failed_save_keeps_the_offsets_unsaved() {
    let mut a = connected([0; 6]);
    update(&mut a, key('o'));
    update(&mut a, key('l'));
    update(
        &mut a,
        Event::SaveDiff {
            offsets: vec![(Joint::Base, 0.5)],
            diff: Ok(vec![]),
        },
    );
    assert!(update(&mut a, key('n')).is_empty());
    assert!(a.has_unsaved());
    update(
        &mut a,
        Event::Saved {
            offsets: vec![(Joint::Base, 0.5)],
            result: Err("disk full".into()),
        },
    );
    assert!(a.has_unsaved());
    assert!(last_log(&a).contains("disk full"));
}

#[test]
fn the_sort_keys_say_the_engine_is_not_there_yet() {
    let mut a = connected([0; 6]);
    for c in ['n', 'r', 'p', 'x'] {
        assert!(update(&mut a, key(c)).is_empty());
        assert!(
            last_log(&a).contains("not available yet"),
            "{}",
            last_log(&a)
        );
    }
    a.engine.available = true;
    let effects = update(&mut a, key('n'));
    assert!(matches!(
        effects.as_slice(),
        [Effect::Engine(super::action::SortKey::Step)]
    ));
}

#[test]
fn a_fault_with_the_pose_unknown_halts_until_resumed() {
    let mut a = connected([0; 6]);
    let (id, _) = the_move(&update(&mut a, key('l')));
    update(
        &mut a,
        Event::Bus(BusEvent::Fault {
            id: Some(id),
            error: crate::servo::BusError::TimedOut {
                waiting_for: "READY",
                after_ms: 3000,
            },
            pose_known: false,
        }),
    );
    assert!(matches!(a.link, LinkStatus::Halted { .. }));
    let log: Vec<String> = a.log.entries().iter().map(|e| e.text.clone()).collect();
    assert!(
        log.iter().any(|l| l.contains("bus fault [timed_out]")),
        "{log:?}"
    );
    assert!(
        update(&mut a, key('l')).is_empty(),
        "nothing sent while halted"
    );
    let effects = update(&mut a, key('u'));
    assert!(matches!(
        effects.as_slice(),
        [Effect::Bus(BusCommand::Resume)]
    ));
}

#[test]
fn a_refused_move_is_logged_and_the_command_falls_back() {
    let mut a = connected([0; 6]);
    let (id, _) = the_move(&update(&mut a, key('l')));
    update(
        &mut a,
        Event::Bus(BusEvent::Refused {
            id,
            refusal: Refusal::PoseUnknown,
        }),
    );
    assert_eq!(a.commanded_deg[0], 0.0);
    assert!(last_log(&a).contains("pose is unknown"), "{}", last_log(&a));
    assert!(!a.is_moving());
}

#[test]
fn a_cartesian_jog_keeps_the_approach_and_goes_through_ik() {
    let mut a = connected([0; 6]);
    let survey = a.config.poses.survey_deg;
    a.commanded_deg[..5].copy_from_slice(&survey);
    let before = a.tool().position_mm;
    let (_, t) = the_move(&update(&mut a, key('w')));
    let ik = a.ik.clone().expect("the IK table has the target");
    let chosen = ik.solution.chosen_candidate().expect("chosen");
    assert_eq!(ik.solution.candidates.len(), 4, "one pitch: four branches");
    assert!((ik.solution.target_mm[0] - (before.x + 2.0)).abs() < 1e-9);
    let after = a.arm.chain.tool(&t.joints_deg).position_mm;
    assert!((after - before - nalgebra::Vector3::new(2.0, 0.0, 0.0)).norm() < 0.5);
    assert!(chosen.rejected.is_none());
    assert_eq!(t.joints_deg[4], survey[4], "the roll stays");
}

#[test]
fn an_unreachable_cartesian_jog_is_refused_with_the_reasons() {
    let mut a = connected([0; 6]);
    // Home is straight up, fully stretched: higher is out of reach.
    assert!(update(&mut a, key('+')).is_empty());
    let text = last_log(&a);
    assert!(
        text.contains("no usable IK candidate") && text.contains("out of reach"),
        "{text}"
    );
    assert!(a.ik.as_ref().is_some_and(|ik| ik.solution.chosen.is_none()));
}

#[test]
fn the_time_scale_key_cycles_the_configured_scales() {
    let mut a = connected([0; 6]);
    let effects = update(&mut a, key('t'));
    assert!(matches!(effects.as_slice(), [Effect::SetTimeScale(s)] if *s == 0.5));
    assert_eq!(a.time_scale(), Some(0.5));
    for _ in 0..3 {
        update(&mut a, key('t'));
    }
    assert_eq!(a.time_scale(), Some(1.0));
}

#[test]
fn the_help_closes_on_any_key_without_acting() {
    let mut a = connected([0; 6]);
    update(&mut a, key('?'));
    assert!(a.help);
    assert!(update(&mut a, key('l')).is_empty());
    assert!(!a.help);
}

#[test]
fn a_real_arm_asks_before_connecting() {
    let mut a = App::new(
        crate::config::shipped(),
        PathBuf::from("config/visarm.toml"),
        BackendKind::Serial {
            port: "/dev/ttyACM0".into(),
        },
        0,
    );
    assert_eq!(a.link, LinkStatus::NotConnected);
    update(&mut a, key('C'));
    assert!(matches!(&a.prompt, Some(Prompt::Connect { port }) if port == "/dev/ttyACM0"));
    assert!(update(&mut a, key('n')).is_empty());
    update(&mut a, key('C'));
    let effects = update(&mut a, key('y'));
    assert!(matches!(effects.as_slice(), [Effect::Connect]));
    assert_eq!(a.link, LinkStatus::Connecting);
}

#[test]
fn a_failed_camera_thread_is_logged_and_the_console_goes_on() {
    let mut a = connected([0; 6]);
    a.camera_fps = Some(2.0);
    let effects = update(
        &mut a,
        Event::Panicked {
            thread: "sim-camera".into(),
            message: "attempt to subtract with overflow".into(),
        },
    );
    assert!(effects.is_empty() && !a.quit);
    assert_eq!(a.camera_fps, None);
    let log: Vec<String> = a.log.entries().iter().map(|e| e.text.clone()).collect();
    assert!(
        log.iter()
            .any(|l| l.contains("sim-camera thread failed: attempt to subtract")),
        "{log:?}"
    );
    the_move(&update(&mut a, key('l')));
}

#[test]
fn any_other_failed_thread_stops_the_arm_and_quits() {
    let mut a = connected([0; 6]);
    let effects = update(
        &mut a,
        Event::Panicked {
            thread: "servo-bus".into(),
            message: "boom".into(),
        },
    );
    assert!(
        matches!(effects.as_slice(), [Effect::SoftStop, Effect::Quit]),
        "{effects:?}"
    );
    assert!(a.quit);
}

#[test]
fn registration_needs_the_eyes_and_the_arm_standing_at_the_survey_pose() {
    // Connected at the survey pose's servo angles (offsets 0, directions +1).
    let mut a = connected([-6, 29, 77, 90, -10, 0]);
    assert!(
        update(&mut a, key('R')).is_empty(),
        "no camera, no registration"
    );
    assert!(last_log(&a).contains("no camera"), "{}", last_log(&a));
    a.engine.available = true;
    let effects = update(&mut a, key('R'));
    assert!(
        matches!(effects.as_slice(), [Effect::Register(q)] if *q == a.config.poses.survey_deg),
        "{effects:?}"
    );
    // One jog away from the survey pose: refused, with the key that gets there.
    update(&mut a, key('l'));
    assert!(update(&mut a, key('R')).is_empty());
    assert!(last_log(&a).contains("press S first"), "{}", last_log(&a));
}

#[test]
fn a_move_the_console_did_not_send_becomes_the_commanded_pose() {
    // The sort run's moves go to the bus directly; the joints panel and the next jog follow.
    let mut a = connected([0; 6]);
    let gate = crate::servo::Gate::from_config(&a.config);
    let survey = a.config.poses.survey_deg;
    let target = Target {
        joints_deg: survey,
        gripper_deg: Some(0.0),
    };
    let plan = gate.plan(&target, a.pose.as_ref()).unwrap();
    update(
        &mut a,
        Event::Bus(BusEvent::MoveStarted {
            id: crate::sort::live::FIRST_MOVE_ID,
            plan,
        }),
    );
    assert_eq!(&a.commanded_deg[..5], &survey[..]);
    // A jog now starts from the survey pose, not from where the console last sent the arm.
    update(
        &mut a,
        Event::Bus(BusEvent::MoveDone {
            id: crate::sort::live::FIRST_MOVE_ID,
            pose: [-6, 29, 77, 90, -10, 0],
        }),
    );
    let (_, t) = the_move(&update(&mut a, key('l')));
    assert_eq!(t.joints_deg[0], survey[0] + 1.0);
    assert_eq!(&t.joints_deg[1..], &survey[1..]);
}

#[test]
fn the_sort_runs_next_move_fills_the_ik_table_with_the_engines_candidate() {
    use super::engine::{EngineView, NextIk};
    use crate::sort::{Planner, Sighting};
    let mut a = connected([-6, 29, 77, 90, -10, 0]);
    let survey = a.config.poses.survey_deg;
    let sighting = Sighting {
        color: "red".into(),
        top_mm: [240.0, 20.0, 30.0],
        yaw_deg: 10.0,
        pixel: [0.0, 0.0],
        area_px: 1000.0,
    };
    let pick = Planner::from_config(&a.config)
        .pick(&sighting, &survey)
        .unwrap();
    let w = pick.above;
    let view = EngineView {
        available: true,
        state: "waiting for a step".into(),
        next_action: Some("move above red cube #1".into()),
        next_ik: Some(NextIk {
            label: "sort: move above red cube #1".into(),
            tool_mm: w.tool_mm,
            choice: w.candidate.unwrap(),
        }),
        detections: Vec::new(),
    };
    update(&mut a, Event::Engine(view));
    let ik =
        a.ik.as_ref()
            .expect("the IK table shows the run's next move");
    assert!(ik.label.starts_with("sort:"), "{}", ik.label);
    let chosen = ik
        .solution
        .chosen_candidate()
        .expect("the engine's candidate");
    // The same question from the same pose: the marked candidate is the planner's.
    assert!((chosen.pitch_deg - w.pitch_deg).abs() < 1e-9);
    assert_eq!(
        ik.solution.chosen,
        Some(w.candidate.unwrap().index),
        "marked by index"
    );
}

fn serial_app() -> App {
    App::new(
        crate::config::shipped(),
        PathBuf::from("config/visarm.toml"),
        BackendKind::Serial {
            port: "/dev/serial/by-id/usb-Arduino_Uno".into(),
        },
        0,
    )
}

#[test]
fn the_connect_key_answers_its_own_question() {
    let mut a = serial_app();
    update(&mut a, key('C'));
    assert!(matches!(a.prompt, Some(Prompt::Connect { .. })));
    let effects = update(&mut a, key('C'));
    assert!(
        matches!(effects.as_slice(), [Effect::Connect]),
        "{effects:?}"
    );
    assert_eq!(a.link, LinkStatus::Connecting);
}

#[test]
fn a_dead_link_is_reopened_by_the_connect_key_after_the_reset_prompt() {
    let mut a = serial_app();
    update(&mut a, key('C'));
    update(&mut a, key('y'));
    connect(&mut a, [0; 6]);
    // The device vanished mid-session: an I/O fault with the pose unknown.
    update(
        &mut a,
        Event::Bus(BusEvent::Fault {
            id: None,
            error: crate::servo::BusError::Io(crate::servo::TransportError::Closed {
                port: "/dev/ttyACM0".into(),
            }),
            pose_known: false,
        }),
    );
    assert!(matches!(a.link, LinkStatus::Halted { .. }));
    assert_eq!(
        last_log(&a),
        "the pose is unknown: nothing is sent until u resumes the bus (if the device is gone, \
         C opens the port again)"
    );
    assert!(update(&mut a, key('C')).is_empty());
    assert!(
        matches!(&a.prompt, Some(Prompt::Connect { port }) if port.ends_with("Arduino_Uno")),
        "the same path is opened again, after the reset warning"
    );
    let effects = update(&mut a, key('y'));
    assert!(matches!(effects.as_slice(), [Effect::Connect]));
    // The bus thread ending is a dead link too.
    connect(&mut a, [0; 6]);
    update(&mut a, Event::Bus(BusEvent::Closed));
    update(&mut a, key('C'));
    assert!(matches!(a.prompt, Some(Prompt::Connect { .. })));
    // A live link is not reopened.
    let mut b = serial_app();
    update(&mut b, key('C'));
    update(&mut b, key('y'));
    connect(&mut b, [0; 6]);
    update(&mut b, key('C'));
    assert!(b.prompt.is_none());
    assert_eq!(last_log(&b), "already connected");
}

#[test]
fn a_resumed_bus_says_it_read_the_pose_back_without_a_reset() {
    let mut a = connected([0; 6]);
    update(
        &mut a,
        Event::Bus(BusEvent::Connected {
            pose: [5, 0, 0, 0, 0, 0],
            angles: [5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            how: crate::servo::Synced::Resumed,
        }),
    );
    let text = a
        .log
        .entries()
        .iter()
        .rev()
        .find(|e| e.text.starts_with("connected"))
        .map(|e| e.text.clone())
        .unwrap_or_default();
    assert!(text.contains("resumed, no reset"), "{text}");
    assert!(!text.contains("boot banner"), "{text}");
}

#[test]
fn space_pauses_the_sort_run_and_the_release_opens_the_bus_latch() {
    let mut a = connected([0; 6]);
    a.engine.available = true;
    let effects = update(&mut a, code(KeyCode::Char(' ')));
    assert!(
        matches!(
            effects.as_slice(),
            [
                Effect::SoftStop,
                Effect::Engine(crate::tui::action::SortKey::Pause)
            ]
        ),
        "{effects:?}"
    );
    let effects = update(&mut a, code(KeyCode::Char(' ')));
    assert!(
        matches!(effects.as_slice(), [Effect::Bus(BusCommand::Release)]),
        "{effects:?}"
    );
    assert!(
        last_log(&a).contains("goes on with n or r"),
        "{}",
        last_log(&a)
    );
}

#[test]
fn a_half_degree_offset_step_that_moves_no_servo_says_so() {
    let mut a = connected([0; 6]);
    update(&mut a, key('o'));
    // 0.0 -> +0.5: the servo angle 0 rounds the same (0.5 rounds away from zero: 1).
    update(&mut a, code(KeyCode::Right));
    update(&mut a, code(KeyCode::Right));
    let texts: Vec<String> = a.log.entries().iter().map(|e| e.text.clone()).collect();
    let notes = texts
        .iter()
        .filter(|t| t.contains("rounds to the same whole-degree servo angle"))
        .count();
    assert_eq!(
        notes, 1,
        "one of the two half-degree steps moves nothing: {texts:?}"
    );
}
