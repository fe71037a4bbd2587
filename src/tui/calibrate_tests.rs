//! Unit tests of the calibration's keys and results in `update`: no I/O.

use super::action::SortKey;
use super::calibration::{CalibrateCommand, CalibrationDone, CalibrationView};
use super::event::{Effect, Event};
use super::log::Level;
use super::state::{App, BackendKind, Prompt, Tab};
use super::update::update;
use crate::config::edit::Edit;
use crate::joint::Joint;
use crate::servo::{BusCommand, BusEvent};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use std::path::PathBuf;

fn connected() -> App {
    let mut a = App::new(
        crate::config::shipped(),
        PathBuf::from("config/visarm.toml"),
        BackendKind::Sim { time_scale: 1.0 },
        0,
    );
    let pose = [-6, 29, 77, 90, -10, 0];
    update(
        &mut a,
        Event::Bus(BusEvent::Connected {
            pose,
            angles: pose.map(f64::from),
            how: crate::servo::Synced::Booted,
        }),
    );
    a
}

fn press(code: KeyCode) -> Event {
    let shift = matches!(code, KeyCode::Char(c) if c.is_ascii_uppercase());
    let m = if shift {
        KeyModifiers::SHIFT
    } else {
        KeyModifiers::NONE
    };
    Event::Key(KeyEvent::new(code, m))
}

fn key(c: char) -> Event {
    press(KeyCode::Char(c))
}

fn last_log(a: &App) -> String {
    a.log.last().map(|e| e.text.clone()).unwrap_or_default()
}

/// Nothing in `effects` reaches the arm (no bus command other than a release, none to the
/// calibration but a pause).
fn sends_nothing(effects: &[Effect]) -> bool {
    effects.iter().all(|e| {
        matches!(
            e,
            Effect::SoftStop
                | Effect::Engine(SortKey::Pause)
                | Effect::Calibrate(CalibrateCommand::Key(SortKey::Pause))
        )
    })
}

fn calibrating() -> App {
    let mut a = connected();
    a.engine.available = true;
    update(&mut a, key('K'));
    let effects = update(&mut a, key('y'));
    assert!(
        matches!(effects.as_slice(), [Effect::Calibrate(CalibrateCommand::Start { pose: Some(p), .. })] if *p == [-6, 29, 77, 90, -10, 0]),
        "{effects:?}"
    );
    a
}

#[test]
fn the_calibrate_key_asks_first_and_needs_the_camera() {
    let mut a = connected();
    assert!(update(&mut a, key('K')).is_empty());
    assert!(last_log(&a).contains("no camera"), "{}", last_log(&a));
    assert!(a.prompt.is_none());
    a.engine.available = true;
    assert!(update(&mut a, key('K')).is_empty(), "it only asks");
    assert_eq!(a.prompt, Some(Prompt::Calibrate { views: 12 }));
    // Any other key declines: nothing is started.
    assert!(update(&mut a, key('n')).is_empty());
    assert!(!a.calibrating());
    assert!(last_log(&a).contains("cancelled"), "{}", last_log(&a));
    // The sort run under way: not now.
    a.engine.state = "running".into();
    assert!(update(&mut a, key('K')).is_empty());
    assert!(a.prompt.is_none());
    assert!(last_log(&a).contains("sort run"), "{}", last_log(&a));
}

#[test]
fn yes_starts_it_on_the_calibration_tab_and_nothing_moves_before_a_step() {
    let a = calibrating();
    assert!(a.calibrating());
    assert_eq!(a.tab, Tab::Calibration);
    assert!(
        last_log(&a).contains("n one view, r run"),
        "{}",
        last_log(&a)
    );
}

#[test]
fn the_keys_in_every_calibration_state() {
    let mut a = calibrating();
    let to_cal = |effects: Vec<Effect>| match effects.as_slice() {
        [Effect::Calibrate(CalibrateCommand::Key(k))] => Some(*k),
        _ => None,
    };
    // Waiting, moving, settling, looking, paused: the sort keys drive the calibration.
    for state in [
        "waiting for a step",
        "stepping: moving",
        "running: looking",
        "paused",
    ] {
        if let Some(c) = a.calibration.as_mut() {
            c.state = state.into();
        }
        assert_eq!(to_cal(update(&mut a, key('n'))), Some(SortKey::Step));
        assert_eq!(to_cal(update(&mut a, key('r'))), Some(SortKey::Run));
        assert_eq!(to_cal(update(&mut a, key('p'))), Some(SortKey::Pause));
        // Every key that would move the arm or change its model is refused.
        for k in ['l', 'h', 'w', 'g', 'H', 'S', 'o', 'R'] {
            assert!(update(&mut a, key(k)).is_empty(), "{k} in {state}");
        }
        assert!(update(&mut a, key('K')).is_empty());
        // The help still opens (and closes).
        update(&mut a, key('?'));
        assert!(a.help);
        update(&mut a, key('?'));
        assert!(!a.help);
    }
    // Quitting asks.
    assert!(update(&mut a, key('q')).is_empty());
    assert!(
        matches!(&a.prompt, Some(Prompt::Quit { reason }) if reason.contains("calibration")),
        "{:?}",
        a.prompt
    );
    update(&mut a, key('N'));
    assert_eq!(
        to_cal(update(&mut a, press(KeyCode::Esc))),
        Some(SortKey::Abort)
    );
    assert_eq!(to_cal(update(&mut a, key('x'))), Some(SortKey::Abort));
    // Ended (aborted, failed or finished): the keys are the sort run's again.
    update(
        &mut a,
        Event::Calibration(CalibrationView {
            active: false,
            state: "calibration aborted".into(),
            total: 12,
            views: Vec::new(),
            fit: None,
        }),
    );
    assert!(!a.calibrating());
    let effects = update(&mut a, key('n'));
    assert!(
        matches!(effects.as_slice(), [Effect::Engine(SortKey::Step)]),
        "{effects:?}"
    );
    assert!(update(&mut a, press(KeyCode::Esc)).is_empty());
}

#[test]
fn space_while_moving_or_looking_sends_nothing_until_the_release() {
    for looking in [false, true] {
        let mut a = calibrating();
        update(&mut a, key('n'));
        if looking {
            if let Some(c) = a.calibration.as_mut() {
                c.state = "stepping: looking".into();
            }
        } else {
            let id = super::calibration_run::FIRST_MOVE_ID;
            let plan = crate::servo::Gate::from_config(&a.config)
                .plan(&a.bus_target(&a.commanded_deg), a.pose.as_ref())
                .unwrap();
            update(&mut a, Event::Bus(BusEvent::MoveStarted { id, plan }));
            assert!(a.is_moving());
        }
        let effects = update(&mut a, key(' '));
        assert!(
            effects.iter().any(|e| matches!(e, Effect::SoftStop)),
            "{effects:?}"
        );
        assert!(
            effects
                .iter()
                .any(|e| matches!(e, Effect::Calibrate(CalibrateCommand::Key(SortKey::Pause)))),
            "{effects:?}"
        );
        assert!(sends_nothing(&effects), "{effects:?}");
        // Latched: neither a step nor a run goes out.
        for k in ['n', 'r'] {
            let effects = update(&mut a, key(k));
            assert!(effects.is_empty(), "{k}: {effects:?}");
            assert!(last_log(&a).contains("latched"), "{}", last_log(&a));
        }
        let effects = update(&mut a, key(' '));
        assert!(
            matches!(effects.as_slice(), [Effect::Bus(BusCommand::Release)]),
            "{effects:?}"
        );
        assert!(
            last_log(&a).contains("calibration goes on with n or r"),
            "{}",
            last_log(&a)
        );
        let effects = update(&mut a, key('n'));
        assert!(
            matches!(
                effects.as_slice(),
                [Effect::Calibrate(CalibrateCommand::Key(SortKey::Step))]
            ),
            "{effects:?}"
        );
    }
}

fn done(config: &crate::config::Config, refusals: Vec<String>) -> CalibrationDone {
    let mut new = config.clone();
    new.joints.get_mut(Joint::Base).offset_deg = 4.03;
    new.joints.get_mut(Joint::Shoulder).offset_deg = -2.81;
    CalibrationDone {
        lines: vec![(Level::Info, "residual: 36.3 px -> 0.4 px RMS".into())],
        refusals,
        edits: vec![
            Edit::new("joints.base.offset_deg", 4.03, 2),
            Edit::new("joints.shoulder.offset_deg", -2.81, 2),
        ],
        config: Box::new(new),
    }
}

#[test]
fn a_good_fit_shows_its_diff_then_y_writes_it_and_the_console_takes_it() {
    let mut a = calibrating();
    let d = done(&a.config, Vec::new());
    let edits = d.edits.clone();
    let effects = update(&mut a, Event::Calibrated(Box::new(d)));
    assert!(
        matches!(effects.as_slice(), [Effect::PrepareCalibrationSave(e)] if *e == edits),
        "{effects:?}"
    );
    assert!(
        a.log
            .entries()
            .iter()
            .any(|e| e.text.contains("0.4 px RMS"))
    );
    let diff = vec![super::save_diff::DiffLine {
        line: 17,
        table: Some("[joints.base]".into()),
        old: "offset_deg = 0.0".into(),
        new: "offset_deg = 4.03".into(),
    }];
    update(&mut a, Event::CalibrationDiff(Ok(diff.clone())));
    assert_eq!(a.prompt, Some(Prompt::SaveCalibration { diff }));
    let effects = update(&mut a, key('y'));
    assert!(
        matches!(effects.as_slice(), [Effect::SaveCalibration(e)] if *e == edits),
        "{effects:?}"
    );
    assert_eq!(
        a.offset_deg(Joint::Base),
        0.0,
        "nothing taken before the write"
    );
    let effects = update(
        &mut a,
        Event::CalibrationSaved(Ok("config/visarm.toml.bak".into())),
    );
    assert!(
        matches!(effects.as_slice(), [Effect::Retune]),
        "{effects:?}"
    );
    assert_eq!(a.offset_deg(Joint::Base), 4.03);
    assert_eq!(a.offset_deg(Joint::Shoulder), -2.81);
    assert!(!a.has_unsaved(), "the file has them now");
    assert!(last_log(&a).contains("visarm.toml.bak"), "{}", last_log(&a));
    assert!(a.calibrated.is_none());
}

#[test]
fn a_poor_fit_is_named_and_never_offered() {
    let mut a = calibrating();
    let d = done(
        &a.config,
        vec!["residual 4.10 px RMS is above calibration.max_residual_px = 2".into()],
    );
    assert!(update(&mut a, Event::Calibrated(Box::new(d))).is_empty());
    assert!(
        last_log(&a).contains("not written: residual 4.10 px"),
        "{}",
        last_log(&a)
    );
    assert!(a.calibrated.is_none() && a.prompt.is_none());
}

#[test]
fn a_declined_diff_writes_nothing() {
    let mut a = calibrating();
    let d = done(&a.config, Vec::new());
    update(&mut a, Event::Calibrated(Box::new(d)));
    update(&mut a, Event::CalibrationDiff(Ok(Vec::new())));
    assert!(update(&mut a, key('n')).is_empty());
    assert!(a.calibrated.is_none());
    assert!(last_log(&a).contains("not written"), "{}", last_log(&a));
    assert_eq!(a.offset_deg(Joint::Base), 0.0);
}
