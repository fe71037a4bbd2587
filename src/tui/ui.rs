//! The screen: on a large terminal every panel at once; on a small one (down to 80x24) the
//! joints stay and the other panels share the space below as tabs.

use super::panels::{calibration, detections, help, ik, joints, live, log, map, prompt, status};
use super::state::{App, Tab};
use super::theme::Theme;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};

/// At least this large, every panel is shown at once.
pub const WIDE_COLUMNS: u16 = 120;
pub const TALL_ROWS: u16 = 34;

pub fn render(frame: &mut Frame, app: &App, theme: &Theme) {
    let area = frame.area();
    let [body, status_area] =
        Layout::vertical([Constraint::Min(0), Constraint::Length(status::HEIGHT)]).areas(area);
    if area.width >= WIDE_COLUMNS && area.height >= TALL_ROWS {
        wide(frame, body, app, theme);
    } else {
        compact(frame, body, app, theme);
    }
    status::render(frame, status_area, app, theme);
    if app.help {
        help::render(frame, app, theme);
    }
    prompt::render(frame, app, theme);
}

fn wide(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area);
    // The live detections get a row per cube the camera sees now (up to half of what the
    // joints leave), the IK table the rest.
    let live_rows = app.live.as_ref().map_or(0, |l| l.rows.len());
    let live_height =
        detections::height_for(live_rows, 5, left.height.saturating_sub(joints::HEIGHT) / 2);
    let [joints_area, ik_area, live_area] = Layout::vertical([
        Constraint::Length(joints::HEIGHT),
        Constraint::Min(0),
        Constraint::Length(live_height),
    ])
    .areas(left);
    // The detections get a row per cube (up to a third of the column), the log the rest.
    let detections_height =
        detections::height_for(app.engine.detections.len(), 5, right.height / 3);
    let [map_area, detections_area, log_area] = Layout::vertical([
        Constraint::Percentage(45),
        Constraint::Length(detections_height),
        Constraint::Min(0),
    ])
    .areas(right);
    joints::render(frame, joints_area, app, theme);
    // The calibration takes the IK panel's place once one was started.
    if app.calibration.is_some() {
        calibration::render(frame, ik_area, app, theme);
    } else {
        ik::render(frame, ik_area, app, theme);
    }
    live::render(frame, live_area, app, theme);
    map::render(frame, map_area, app, theme);
    detections::render(frame, detections_area, app, theme);
    log::render(frame, log_area, app, theme);
}

fn compact(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let [joints_area, tabs_area, panel_area] = Layout::vertical([
        Constraint::Length(joints::HEIGHT),
        Constraint::Length(1),
        Constraint::Min(0),
    ])
    .areas(area);
    joints::render(frame, joints_area, app, theme);
    let key = app.keymap.key_for(super::action::KeyAction::NextTab);
    let mut spans = vec![Span::styled(format!(" {key} ▸ "), theme.dim())];
    for (i, tab) in Tab::listed(app.calibration.is_some()).iter().enumerate() {
        if i > 0 {
            spans.push(Span::styled(" │ ", theme.dim()));
        }
        let style = if *tab == app.tab {
            theme.selected()
        } else {
            ratatui::style::Style::default()
        };
        spans.push(Span::styled(format!(" {} ", tab.title()), style));
    }
    frame.render_widget(
        ratatui::widgets::Paragraph::new(Line::from(spans)),
        tabs_area,
    );
    match app.tab {
        Tab::Log => log::render(frame, panel_area, app, theme),
        Tab::Ik => ik::render(frame, panel_area, app, theme),
        Tab::Map => map::render(frame, panel_area, app, theme),
        Tab::Detections => detections::render(frame, panel_area, app, theme),
        Tab::Live => live::render(frame, panel_area, app, theme),
        Tab::Calibration => calibration::render(frame, panel_area, app, theme),
    }
}
