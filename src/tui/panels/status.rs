//! The status line (backend and time scale, link, stop latch, recording, mode, camera, config
//! file with an unsaved mark, the firmware and how late a stop lands), the sort engine's state and next action on a line of its own
//! (it is long, and what an operator stepping a run reads), and a line of key hints.

use crate::tui::action::KeyAction;
use crate::tui::state::{App, BackendKind, LinkStatus, Mode, StopLatency};
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

pub const HEIGHT: u16 = 3;

/// A port name longer than this shows only its end (`/dev/serial/by-id/…` names run to 60
/// characters and would push the stop latch off an 80-column line), chars.
const PORT_CHARS: usize = 24;

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let sep = || Span::styled(" │ ", theme.dim());
    let backend = match &app.backend {
        BackendKind::Sim { time_scale } => format!("sim ×{}", speed(*time_scale)),
        BackendKind::Serial { port } => tail(port, PORT_CHARS),
    };
    let (link, link_style) = match &app.link {
        LinkStatus::NotConnected => ("not connected".to_string(), theme.warn()),
        LinkStatus::Connecting => ("connecting…".to_string(), theme.warn()),
        LinkStatus::Ready => ("ready".to_string(), theme.ok()),
        // The segment in flight: the firmware is moving through it now.
        LinkStatus::Moving { done, of, .. } if done < of => {
            (format!("moving seg {}/{of}", done + 1), theme.warn())
        }
        LinkStatus::Moving { done, of, .. } => (format!("moving {done}/{of}"), theme.warn()),
        LinkStatus::Halted { .. } => ("HALTED".to_string(), theme.error()),
        LinkStatus::Closed => ("closed".to_string(), theme.error()),
    };
    let mode = match app.mode {
        Mode::Jog => "JOG".to_string(),
        Mode::Tune => "TUNE".to_string(),
    };
    let camera = match app.camera_fps {
        Some(fps) => format!("cam {fps:.0}/s"),
        None => "no cam".to_string(),
    };
    let engine = match (&app.engine.available, &app.engine.next_action) {
        (false, _) => "sort: engine n/a".to_string(),
        (true, Some(next)) => format!("sort: {} → {next}", app.engine.state),
        (true, None) => format!("sort: {}", app.engine.state),
    };
    let file = app.config_path.file_name().map_or_else(
        || app.config_path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let unsaved = if app.has_unsaved() { "*" } else { "" };
    // Shown once the bus has said who answered on connect.
    let firmware = app.firmware.as_ref().map(|f| match app.stop_latency {
        None => format!("fw {f}"),
        Some(StopLatency::Measured(ms)) => format!("fw {f}, stop {ms} ms"),
        Some(StopLatency::AtMost(ms)) => format!("fw {f}, stop ≤{ms} ms"),
    });
    // What must never be cut off an 80-column line comes first: the link, the stop latch and
    // the recording; the firmware's name and stop bound last.
    let mut spans = vec![
        Span::styled(backend, theme.title()),
        sep(),
        Span::styled(link, link_style),
    ];
    if app.stop_latched {
        spans.push(sep());
        spans.push(Span::styled(
            "STOP",
            theme
                .error()
                .add_modifier(ratatui::style::Modifier::REVERSED),
        ));
    }
    if app.recording {
        spans.push(sep());
        spans.push(Span::styled("● REC", theme.error()));
    }
    spans.extend([
        sep(),
        Span::raw(mode),
        sep(),
        Span::raw(camera),
        sep(),
        Span::styled(
            format!("{file}{unsaved}"),
            if app.has_unsaved() {
                theme.warn()
            } else {
                ratatui::style::Style::default()
            },
        ),
    ]);
    if let Some(f) = firmware {
        spans.push(sep());
        spans.push(Span::raw(f));
    }
    let k = |a: KeyAction| app.keymap.key_for(a);
    let hints = format!(
        "{}:help {}:quit 1-6:joint {}{}:jog []:step {}:tune {}:save {}:stop {}:panel",
        k(KeyAction::Help),
        k(KeyAction::Quit),
        k(KeyAction::Minus),
        k(KeyAction::Plus),
        k(KeyAction::TuneOffsets),
        k(KeyAction::SaveOffsets),
        k(KeyAction::SoftStop),
        k(KeyAction::NextTab),
    );
    let lines = vec![
        Line::from(spans),
        Line::raw(engine),
        Line::styled(hints, theme.dim()),
    ];
    frame.render_widget(Paragraph::new(lines), area);
}

/// The last `max` characters of `s`, an ellipsis first when it was cut.
fn tail(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n <= max {
        return s.to_string();
    }
    let kept: String = s.chars().skip(n + 1 - max).collect();
    format!("…{kept}")
}

/// `1`, `10`, `0.5`: simulated seconds per wall second.
fn speed(time_scale: f64) -> String {
    let s = 1.0 / time_scale;
    if (s - s.round()).abs() < 1e-6 {
        format!("{s:.0}")
    } else {
        format!("{s:.2}")
    }
}
