//! The console's panels and key flows, drawn into an off-screen terminal and compared with
//! reviewed snapshots (`tests/it/snapshots/`). Colours are off (`NO_COLOR`-style): the
//! snapshots hold the text, which is what must not change unnoticed.

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::Rect;
use std::path::{Path, PathBuf};
use visarm::config::Config;
use visarm::servo::{BusCommand, BusEvent, Gate, Target};
use visarm::tui::engine::{DetectionRow, EngineView, RowStatus};
use visarm::tui::panels;
use visarm::tui::state::{App, BackendKind, Tab, TruthView};
use visarm::tui::theme::Theme;
use visarm::tui::{Effect, Event, ui, update};

const CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/visarm.toml");

fn config() -> Config {
    Config::load(Path::new(CONFIG)).unwrap()
}

/// A console on the simulator, connected at the boot pose, the clock at 00:00:00.
pub(crate) fn console() -> App {
    let mut app = App::new(
        config(),
        PathBuf::from("config/visarm.toml"),
        BackendKind::Sim { time_scale: 1.0 },
        0,
    );
    feed(
        &mut app,
        BusEvent::Connected {
            pose: [0; 6],
            angles: [0.0; 6],
            how: visarm::servo::Synced::Booted,
        },
    );
    app
}

fn feed(app: &mut App, e: BusEvent) {
    update(app, Event::Bus(e));
}

fn press(app: &mut App, code: KeyCode) -> Vec<Effect> {
    update(app, Event::Key(KeyEvent::new(code, KeyModifiers::NONE)))
}

pub(crate) fn keys(app: &mut App, text: &str) -> Vec<Effect> {
    text.chars()
        .flat_map(|c| press(app, KeyCode::Char(c)))
        .collect()
}

/// Runs the moves the effects ask for through a real gate built from the file's config (as
/// the bus thread's is, before any tuning), as the bus thread would: started, each segment,
/// done.
/// Plays the bus thread: a retune replaces its gate, a move runs through it.
pub(crate) fn run_moves(app: &mut App, effects: &[Effect]) {
    let mut gate = Gate::from_config(&app.config);
    for e in effects {
        if let Effect::Retune = e {
            gate = Gate::from_config(&app.config);
        }
        let Effect::Bus(BusCommand::Move { id, target }) = e else {
            continue;
        };
        let plan = gate.plan(target, app.pose.as_ref()).unwrap();
        feed(
            app,
            BusEvent::MoveStarted {
                id: *id,
                plan: plan.clone(),
            },
        );
        for (i, seg) in plan.segments().iter().enumerate() {
            feed(
                app,
                BusEvent::Sending {
                    id: *id,
                    index: i + 1,
                    of: plan.segments().len(),
                    line: seg.line(),
                },
            );
            feed(
                app,
                BusEvent::Segment {
                    id: *id,
                    index: i + 1,
                    of: plan.segments().len(),
                    line: seg.line(),
                    pose: seg.servo_deg(),
                    angles: seg.servo_deg().map(f64::from),
                },
            );
        }
        feed(
            app,
            BusEvent::MoveDone {
                id: *id,
                pose: plan.target(),
            },
        );
    }
}

pub(crate) fn screen(app: &App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| ui::render(f, app, &Theme::plain())).unwrap();
    t
}

fn panel(
    w: u16,
    h: u16,
    draw: impl FnOnce(&mut ratatui::Frame, Rect, &Theme),
) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| draw(f, f.area(), &Theme::plain())).unwrap();
    t
}

/// Our firmware's `HELLO` answer as the bus reports it.
fn our_firmware(pca_ok: bool, reset: &str) -> BusEvent {
    BusEvent::Firmware {
        id: visarm::servo::FirmwareId::Visarm {
            version: "0.1.0".into(),
            pca_ok,
            reset: reset.into(),
        },
    }
}

fn truth_at_survey() -> TruthView {
    TruthView {
        joints_deg: [-4.0, 28.6, 77.1, 90.0, -10.0],
        tool_mm: [139.9, -9.6, 166.3],
        cubes: vec![
            ("red".into(), [250.0, 10.0]),
            ("blue".into(), [280.0, -60.0]),
        ],
    }
}

pub(crate) fn at_survey() -> App {
    let mut app = console();
    let effects = keys(&mut app, "S");
    run_moves(&mut app, &effects);
    app.truth = Some(truth_at_survey());
    app
}

#[test]
fn joints_panel() {
    let mut app = at_survey();
    keys(&mut app, "3");
    let t = panel(80, panels::joints::HEIGHT, |f, a, th| {
        panels::joints::render(f, a, &app, th)
    });
    insta::assert_snapshot!(t.backend());
}

#[test]
fn ik_panel_after_a_cartesian_jog() {
    let mut app = at_survey();
    let effects = keys(&mut app, "w");
    assert_eq!(effects.len(), 1);
    let t = panel(100, 12, |f, a, th| panels::ik::render(f, a, &app, th));
    insta::assert_snapshot!(t.backend());
}

#[test]
fn ik_panel_for_an_unreachable_target() {
    let mut app = console();
    assert!(keys(&mut app, "+").is_empty());
    let t = panel(80, 10, |f, a, th| panels::ik::render(f, a, &app, th));
    insta::assert_snapshot!(t.backend());
}

#[test]
fn log_panel_wraps_and_scrolls() {
    let mut app = at_survey();
    let t = panel(80, 12, |f, a, th| panels::log::render(f, a, &app, th));
    insta::assert_snapshot!("log_newest", t.backend());
    press(&mut app, KeyCode::PageUp);
    let t = panel(80, 12, |f, a, th| panels::log::render(f, a, &app, th));
    insta::assert_snapshot!("log_scrolled_back", t.backend());
}

#[test]
fn detections_panel_placeholder_and_with_an_engine() {
    let mut app = console();
    let t = panel(80, 6, |f, a, th| panels::detections::render(f, a, &app, th));
    insta::assert_snapshot!("detections_unavailable", t.backend());
    app.engine = EngineView {
        available: true,
        state: "running".into(),
        next_action: Some("pick red #1".into()),
        next_ik: None,
        detections: vec![DetectionRow {
            color: "red".into(),
            pixel: [640.0, 360.0],
            robot_mm: Some([250.0, 10.0, 15.0]),
            area_px: 2500.0,
            yaw_deg: 12.5,
            status: RowStatus::Picking,
        }],
    };
    let t = panel(80, 6, |f, a, th| panels::detections::render(f, a, &app, th));
    insta::assert_snapshot!("detections_with_engine", t.backend());
}

#[test]
fn map_panel() {
    let app = at_survey();
    let t = panel(80, 20, |f, a, th| panels::map::render(f, a, &app, th));
    insta::assert_snapshot!(t.backend());
}

#[test]
fn status_line_shows_backend_link_mode_file_and_latch() {
    let mut app = console();
    let t = panel(80, 3, |f, a, th| panels::status::render(f, a, &app, th));
    insta::assert_snapshot!("status_ready", t.backend());
    keys(&mut app, "o");
    keys(&mut app, "l");
    press(&mut app, KeyCode::Char(' '));
    let t = panel(80, 3, |f, a, th| panels::status::render(f, a, &app, th));
    insta::assert_snapshot!("status_tuning_unsaved_latched", t.backend());
}

#[test]
fn the_status_line_names_the_segment_in_flight() {
    let mut app = console();
    let start = BusEvent::Sending {
        id: 1,
        index: 2,
        of: 3,
        line: "SET 1 0 0 0 0 0".into(),
    };
    feed(&mut app, start);
    let t = panel(80, 3, |f, a, th| panels::status::render(f, a, &app, th));
    let text = format!("{:?}", t.backend());
    assert!(text.contains("moving seg 2/3"), "{text}");
}

#[test]
fn the_whole_screen_fits_80x24_and_grows() {
    let mut app = at_survey();
    insta::assert_snapshot!("screen_80x24_log", screen(&app, 80, 24).backend());
    app.tab = Tab::Map;
    insta::assert_snapshot!("screen_80x24_map", screen(&app, 80, 24).backend());
    app.tab = Tab::Log;
    insta::assert_snapshot!("screen_160x45", screen(&app, 160, 45).backend());
}

#[test]
fn the_help_lists_every_key_on_80x24() {
    let mut app = console();
    keys(&mut app, "?");
    let t = screen(&app, 80, 24);
    let text = t.backend().to_string();
    for key in [
        "Ctrl-s", "Space", "← h", "→ l", "Ctrl-c", "PageUp", "H ", "S ", "?",
    ] {
        assert!(text.contains(key), "{key} missing from the help:\n{text}");
    }
    insta::assert_snapshot!(t.backend());
}

#[test]
fn flow_jog() {
    let mut app = console();
    let effects = keys(&mut app, "2]lll");
    assert_eq!(effects.len(), 3, "three presses, three moves");
    run_moves(&mut app, &effects);
    assert_eq!(app.pose, Some([0, 6, 0, 0, 0, 0]));
    insta::assert_snapshot!(screen(&app, 80, 24).backend());
}

#[test]
fn flow_tune() {
    let mut app = at_survey();
    // As the loop does: each key's effects are carried out before the next key.
    for k in ["1", "o", "]", "l", "l"] {
        let effects = keys(&mut app, k);
        run_moves(&mut app, &effects);
    }
    assert_eq!(
        app.pose.map(|p| p[0]),
        Some(-4),
        "survey base -6 with offset +2"
    );
    insta::assert_snapshot!(screen(&app, 80, 24).backend());
}

#[test]
fn flow_save_shows_the_diff_of_the_real_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("visarm.toml");
    std::fs::copy(CONFIG, &path).unwrap();
    let mut app = at_survey();
    app.config_path = path.clone();
    keys(&mut app, "1o]l");
    let effects = update(
        &mut app,
        Event::Key(KeyEvent::new(KeyCode::Char('s'), KeyModifiers::CONTROL)),
    );
    let [Effect::PrepareSave(offsets)] = effects.as_slice() else {
        panic!("{effects:?}")
    };
    let diff = visarm::tui::save_diff::save_diff(&path, offsets);
    update(
        &mut app,
        Event::SaveDiff {
            offsets: offsets.clone(),
            diff,
        },
    );
    app.config_path = PathBuf::from("config/visarm.toml");
    insta::assert_snapshot!(screen(&app, 80, 24).backend());
}

#[test]
fn flow_step_without_an_engine() {
    let mut app = console();
    keys(&mut app, "n");
    app.tab = Tab::Detections;
    let text = screen(&app, 80, 24).backend().to_string();
    assert!(text.contains("not attached yet"), "{text}");
    app.tab = Tab::Log;
    insta::assert_snapshot!(screen(&app, 80, 24).backend());
}

#[test]
fn a_move_target_keeps_the_gripper() {
    // Guard for the snapshots above: jogs carry the commanded gripper, never None.
    let mut app = console();
    let effects = keys(&mut app, "l");
    let Some(Effect::Bus(BusCommand::Move { target, .. })) = effects.first() else {
        panic!("{effects:?}")
    };
    assert_eq!(
        *target,
        Target {
            joints_deg: [1.0, 0.0, 0.0, 0.0, 0.0],
            gripper_deg: Some(0.0)
        }
    );
}

#[test]
fn the_status_line_names_the_firmware_and_its_stop_latency() {
    let mut app = console();
    let t = panel(120, 3, |f, a, th| panels::status::render(f, a, &app, th));
    assert!(
        !format!("{:?}", t.backend()).contains("fw "),
        "unknown until the bus says"
    );
    feed(&mut app, our_firmware(true, "external"));
    feed(&mut app, BusEvent::StopLatency { id: 1, ms: 24 });
    let t = panel(120, 3, |f, a, th| panels::status::render(f, a, &app, th));
    let text = format!("{:?}", t.backend());
    assert!(text.contains("fw visarm 0.1.0, stop 24 ms"), "{text}");
    // The original: the bound of the last plan (its longest segment).
    let mut app = console();
    feed(
        &mut app,
        BusEvent::Firmware {
            id: visarm::servo::FirmwareId::Original,
        },
    );
    let plan = Gate::from_config(&config())
        .plan(
            &Target {
                joints_deg: [60.0, 0.0, 0.0, 0.0, 0.0],
                gripper_deg: Some(0.0),
            },
            Some(&[0; 6]),
        )
        .unwrap();
    let bound = plan.worst_stop_latency_ms();
    feed(&mut app, BusEvent::MoveStarted { id: 1, plan });
    let t = panel(120, 3, |f, a, th| panels::status::render(f, a, &app, th));
    let text = format!("{:?}", t.backend());
    assert!(
        text.contains(&format!("fw original, stop ≤{bound} ms")),
        "{text}"
    );
}

/// On an 80-column terminal with a long port name and the firmware known, the stop latch and
/// the recording mark are still on screen: they come before what may be cut.
#[test]
fn the_stop_latch_survives_a_narrow_status_line() {
    let mut app = console();
    app.backend = BackendKind::Serial {
        port: "/dev/serial/by-id/usb-Arduino__www.arduino.cc__0043_7573-if00".into(),
    };
    feed(
        &mut app,
        BusEvent::Firmware {
            id: visarm::servo::FirmwareId::Original,
        },
    );
    app.stop_latched = true;
    app.recording = true;
    let t = panel(80, 3, |f, a, th| panels::status::render(f, a, &app, th));
    let buffer = t.backend().buffer();
    let first: String = (0..80).map(|x| buffer[(x, 0)].symbol()).collect();
    assert!(first.contains("STOP"), "{first}");
    assert!(first.contains("● REC"), "{first}");
    assert!(
        first.starts_with("…") && first.contains("7573-if00 │"),
        "{first}"
    );
}

/// Our firmware's HELLO names why the board last started and whether the servo driver chip
/// answered: the log says both, and warns when the chip is missing (the servos will not move).
#[test]
fn the_log_names_the_reset_cause_and_warns_of_a_missing_servo_driver() {
    let mut app = console();
    feed(&mut app, our_firmware(false, "brown-out"));
    let texts: Vec<(String, String)> = app
        .log
        .entries()
        .iter()
        .map(|e| (format!("{:?}", e.level), e.text.clone()))
        .collect();
    assert!(
        texts
            .iter()
            .any(|(_, t)| t.contains("visarm 0.1.0") && t.contains("last reset: brown-out")),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|(l, t)| l == "Warn" && t.contains("no PCA9685")),
        "{texts:?}"
    );
    // With the chip there: no warning.
    let mut app = console();
    feed(&mut app, our_firmware(true, "external"));
    assert!(
        !app.log.entries().iter().any(|e| e.text.contains("PCA9685")),
        "{:?}",
        app.log.entries()
    );
}
