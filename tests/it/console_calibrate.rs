//! The console's calibration (`K`) on a biased simulator, in the real binary inside tmux at
//! 80x24: it asks, steps the survey view, runs on through every view (the Calib tab shows
//! them), shows the diff and on `y` writes offsets close to the simulator's bias into the
//! config, comments kept, the old file kept as `.bak`.

use crate::console_e2e::{Pane, is_ready};
use crate::support::{CALIBRATION_BIAS, CALIBRATION_BIAS_ARG, PATIENCE};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use std::time::{Duration, Instant};
use visarm::calibrate_arm::ViewRecord;
use visarm::tui::calibration::CalibrationView;
use visarm::tui::panels;
use visarm::tui::theme::Theme;
use visarm::tui::{Event, update};

#[test]
fn the_console_calibrates_a_biased_simulator_and_writes_the_offsets() {
    // One steady frame per view: the pipeline, not the noise, is under test here (as in
    // calibrate_arm_cli's test of the command).
    let pane = Pane::start_replacing(
        "0.2",
        &format!("--sim-bias {CALIBRATION_BIAS_ARG}"),
        &[
            ("frames_per_view = 3 ", "frames_per_view = 1 "),
            ("joint_noise_deg = 0.1 ", "joint_noise_deg = 0.0 "),
        ],
    );
    let before = std::fs::read_to_string(pane.config()).unwrap();
    pane.wait_for("ready", is_ready);
    pane.keys(&["K"]);
    pane.wait_for("the question", |s| {
        s.contains("Calibrate the arm?") && s.contains("12 views")
    });
    pane.keys(&["y"]);
    pane.wait_for("the calibration tab", |s| {
        s.contains("Calibration · view 0/12 · waiting for a step")
    });
    // One step: the survey pose, settled and registered, and nothing more.
    pane.keys(&["n"]);
    let s = pane.wait_for("the survey view", |s| {
        s.contains("survey") && s.contains("corners") && s.contains("waiting for a step")
    });
    // The next view is chosen (its target shown) and waits for the next step.
    assert!(s.contains("CALIBRATING view 2/12"), "{s}");
    pane.keys(&["r"]);
    // Twelve views and their registrations: longer than one wait's patience on a loaded
    // machine, so polled here with a deadline of its own.
    let deadline = Instant::now() + 4 * PATIENCE;
    let s = loop {
        let s = pane.screen();
        if s.contains("Write the calibration?") {
            break s;
        }
        assert!(Instant::now() < deadline, "no diff:\n{s}\n{}", pane.log());
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(
        s.contains("+ offset_deg = 4.0") || s.contains("+ offset_deg = 3.9"),
        "{s}"
    );
    pane.keys(&["y"]);
    let deadline = Instant::now() + PATIENCE;
    let after = loop {
        let text = std::fs::read_to_string(pane.config()).unwrap();
        if text != before {
            break text;
        }
        assert!(Instant::now() < deadline, "not written:\n{}", pane.screen());
        std::thread::sleep(Duration::from_millis(50));
    };
    let written = visarm::config::Config::parse(&after, &pane.config()).unwrap();
    for (joint, truth) in CALIBRATION_BIAS {
        let j = visarm::joint::Joint::from_key(joint).unwrap();
        let v = written.joints.get(j).offset_deg;
        eprintln!("{joint}: written {v:.2}, simulator's bias {truth}");
        assert!((v - truth).abs() < 0.2, "{joint}: {v} vs {truth}");
    }
    assert_eq!(before.lines().count(), after.lines().count());
    assert!(
        after.contains("# servo minus joint angle, deg"),
        "comments kept"
    );
    let backup = std::fs::read_to_string(pane.dir.path().join("visarm.toml.bak")).unwrap();
    assert_eq!(backup, before, "the previous file is kept as .bak");
    // The console took the new values: nothing is unsaved, the log says where it went.
    let deadline = Instant::now() + PATIENCE;
    while !pane.log().contains("calibration written") {
        assert!(Instant::now() < deadline, "no log line:\n{}", pane.log());
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(!pane.screen().contains("visarm.toml*"), "{}", pane.screen());
}

fn record(
    index: usize,
    q: [f64; 5],
    seen: Option<(usize, f64)>,
    fit: Option<[f64; 4]>,
) -> ViewRecord {
    ViewRecord {
        index,
        joints_deg: q,
        held_out: index >= 10,
        frames: usize::from(seen.is_some()) * 3,
        corners: seen.map(|s| s.0),
        rms_px: seen.map(|s| s.1),
        missed: None,
        fit_after: fit.map(|f| (f, 0.31)),
    }
}

#[test]
fn the_calibration_panel_mid_way() {
    let mut app = crate::console_panels::at_survey();
    let mut views = vec![
        record(0, [-6.0, 29.0, 77.0, 90.0, -10.0], Some((54, 0.18)), None),
        record(
            1,
            [1.5, 33.2, 70.1, 96.3, -10.0],
            Some((54, 0.21)),
            Some([3.1, -2.2, 1.9, -4.1]),
        ),
        record(
            2,
            [-12.8, 24.6, 81.9, 84.0, -10.0],
            Some((48, 0.25)),
            Some([3.9, -2.9, 2.4, -4.9]),
        ),
    ];
    let mut missed = record(3, [7.9, 38.5, 66.0, 101.2, -10.0], None, None);
    missed.missed =
        Some("only 12 board corners registered (calibration.min_view_corners = 30)".into());
    views.push(missed);
    views.push(record(4, [-3.3, 20.7, 85.5, 79.9, -10.0], None, None));
    update(
        &mut app,
        Event::Calibration(CalibrationView {
            active: true,
            state: "running: looking".into(),
            total: 12,
            views,
            fit: Some(([3.9, -2.9, 2.4, -4.9], 0.31)),
        }),
    );
    let mut t = Terminal::new(TestBackend::new(80, 9)).unwrap();
    t.draw(|f| panels::calibration::render(f, f.area(), &app, &Theme::plain()))
        .unwrap();
    insta::assert_snapshot!(t.backend());
    let mut t = Terminal::new(TestBackend::new(80, panels::joints::HEIGHT)).unwrap();
    t.draw(|f| panels::joints::render(f, f.area(), &app, &Theme::plain()))
        .unwrap();
    let title = format!("{:?}", t.backend().buffer());
    assert!(
        t.backend().to_string().contains("CALIBRATING view 5/12"),
        "{title}"
    );
}
