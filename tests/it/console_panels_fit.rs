//! The IK, Detections and Live panels fit the screen they are on, at 80x24 (tabs) and 120x40
//! (every panel at once): the IK table abbreviates and drops columns by width instead of cutting
//! words, the detections list every cube, or follow the one being picked when there are more,
//! and the live detections show beside them.

use crate::console_panels::{at_survey, console, keys, screen};
use visarm::tui::engine::{DetectionRow, EngineView, RowStatus};
use visarm::tui::live_detect::{LiveDetections, LiveRow};
use visarm::tui::state::{App, Tab};

/// Words the old IK panel cut at 120x40.
const CUT: [&str; 3] = ["branc ", "out of r ", "err m "];

fn assert_nothing_cut(text: &str) {
    for cut in CUT {
        assert!(!text.contains(cut), "'{cut}' cut in:\n{text}");
    }
}

#[test]
fn the_ik_panel_fits_120x40_and_80x24() {
    let mut app = at_survey();
    assert_eq!(keys(&mut app, "w").len(), 1, "one Cartesian jog");
    let wide = screen(&app, 120, 40);
    let text = wide.backend().to_string();
    assert_nothing_cut(&text);
    assert!(text.contains("br.") && text.contains("F/up"), "{text}");
    assert!(
        text.contains("q4 limit"),
        "wrist_pitch limit abbreviated: {text}"
    );
    insta::assert_snapshot!("ik_fit_120x40", wide.backend());
    app.tab = Tab::Ik;
    let small = screen(&app, 80, 24);
    let text = small.backend().to_string();
    assert_nothing_cut(&text);
    assert!(
        text.contains("err mm") && text.contains("front/elbow-up"),
        "{text}"
    );
    insta::assert_snapshot!("ik_fit_80x24", small.backend());
}

#[test]
fn an_unreachable_target_fits_120x40() {
    let mut app = console();
    assert!(keys(&mut app, "+").is_empty(), "refused: no move");
    let t = screen(&app, 120, 40);
    let text = t.backend().to_string();
    assert_nothing_cut(&text);
    assert!(text.contains("unreachable"), "{text}");
    insta::assert_snapshot!("ik_unreachable_fit_120x40", t.backend());
}

const COLOURS: [&str; 6] = ["red", "green", "blue", "yellow", "orange", "purple"];

/// `n` cubes: the first `placed` placed, the next one being picked, the rest queued.
fn with_cubes(mut app: App, n: usize, placed: usize) -> App {
    let detections = (0..n)
        .map(|i| DetectionRow {
            color: COLOURS[i % COLOURS.len()].to_string(),
            pixel: [400.0 + 40.0 * i as f64, 300.0 + 10.0 * i as f64],
            robot_mm: Some([200.0 + 10.0 * i as f64, -60.0 + 20.0 * i as f64, 15.0]),
            area_px: 2400.0 + i as f64,
            yaw_deg: 5.0 * i as f64,
            status: match i {
                i if i < placed => RowStatus::Placed,
                i if i == placed => RowStatus::Picking,
                _ => RowStatus::Queued,
            },
        })
        .collect();
    app.engine = EngineView {
        available: true,
        state: "running".into(),
        next_action: Some(format!("pick cube #{}", placed + 1)),
        next_ik: None,
        detections,
    };
    app
}

/// The lines of the Detections panel: from its title to its bottom border.
fn detections_panel(text: &str) -> Vec<String> {
    panel_lines(text, "Detections")
}

#[test]
fn six_cubes_all_show_at_120x40() {
    let app = with_cubes(at_survey(), 6, 2);
    let t = screen(&app, 120, 40);
    let panel = detections_panel(&t.backend().to_string());
    for colour in COLOURS {
        assert!(
            panel.iter().any(|l| l.contains(colour)),
            "{colour} missing:\n{}",
            panel.join("\n")
        );
    }
    assert!(!panel[0].contains("rows"), "no window needed: {}", panel[0]);
    insta::assert_snapshot!("detections_fit_120x40", t.backend());
}

#[test]
fn more_cubes_than_rows_follow_the_pick_at_80x24() {
    let mut app = with_cubes(console(), 12, 9);
    app.tab = Tab::Detections;
    let t = screen(&app, 80, 24);
    let panel = detections_panel(&t.backend().to_string());
    // Title, header, then the rows that fit; the cube being picked is among them.
    let shown = panel.len() - 2;
    assert!(shown < 12, "{}", panel.join("\n"));
    assert!(
        panel[0].contains(&format!("rows {}–{}", 12 - shown + 1, 12)),
        "{}",
        panel.join("\n")
    );
    assert!(
        panel.iter().any(|l| l.contains("picking")),
        "{}",
        panel.join("\n")
    );
    insta::assert_snapshot!("detections_scrolled_80x24", t.backend());
}

/// What the camera sees now: `n` cubes, placed from this frame's board pose.
fn with_live(mut app: App, n: usize) -> App {
    let rows = (0..n)
        .map(|i| LiveRow {
            color: COLOURS[i % COLOURS.len()].to_string(),
            pixel: [420.0 + 40.0 * i as f64, 310.0 + 10.0 * i as f64],
            robot_mm: Some([205.0 + 10.0 * i as f64, -55.0 + 20.0 * i as f64, 15.0]),
            area_px: 2300.0 + i as f64,
            yaw_deg: 4.0 * i as f64,
        })
        .collect();
    app.live = Some(LiveDetections {
        rows,
        pose_source: "tracked".into(),
        pose_from_frame: true,
        frame_ms: 12_500,
    });
    app
}

/// The lines of the panel titled `title`: from its title to its bottom border.
fn panel_lines(text: &str, title: &str) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let top = lines
        .iter()
        .position(|l| l.contains(&format!("┌ {title}")))
        .unwrap_or_else(|| panic!("no {title} panel:\n{text}"));
    let at = lines[top].find(&format!("┌ {title}")).unwrap();
    let col = lines[top][..at].chars().count();
    lines[top..]
        .iter()
        .map(|l| l.chars().skip(col).collect::<String>())
        .take_while(|l| !l.starts_with('└'))
        .collect()
}

#[test]
fn the_live_detections_show_beside_the_tracked_cubes_when_every_panel_is_shown() {
    // The smallest screen that shows every panel at once, and the one the issue was seen on.
    for (w, h) in [(120, 34), (120, 40)] {
        let app = with_live(with_cubes(at_survey(), 6, 2), 6);
        let t = screen(&app, w, h);
        let text = t.backend().to_string();
        let live = panel_lines(&text, "Live");
        assert!(
            live[0].contains("Live · 6 cube(s)") && live[0].contains("(this frame)"),
            "{w}x{h}:\n{text}"
        );
        for colour in COLOURS {
            assert!(
                live.iter().any(|l| l.contains(colour)),
                "{w}x{h}: live {colour} missing:\n{text}"
            );
        }
        // Apart from the run's tracked cubes, and the other panels stay.
        let tracked = detections_panel(&text);
        assert!(tracked.iter().any(|l| l.contains("picking")), "{text}");
        for title in ["┌ Joints", "┌ IK", "┌ Map", "┌ Log"] {
            assert!(text.contains(title), "{w}x{h}: {title} missing:\n{text}");
        }
    }
}
