//! Detections: each cube the vision pipeline sees — colour, pixel, robot-frame position, area,
//! yaw — and where it is in the sort run.

use super::block;
use crate::tui::state::App;
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::{Constraint, Rect};
use ratatui::style::Style;
use ratatui::widgets::{Cell, Paragraph, Row, Table, Wrap};

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let engine = &app.engine;
    if !engine.available {
        let text = "The vision pipeline and the sort engine are not attached yet: no \
                    detections. The sort keys (n step, r run, p pause, x abort) log that.";
        frame.render_widget(
            Paragraph::new(text)
                .style(theme.dim())
                .wrap(Wrap { trim: true })
                .block(block("Detections", theme)),
            area,
        );
        return;
    }
    let title = format!("Detections · {}", engine.detections.len());
    let header =
        Row::new(["colour", "pixel", "robot mm", "area px", "yaw", "status"]).style(theme.dim());
    let rows: Vec<Row> = engine
        .detections
        .iter()
        .map(|d| {
            let robot = d.robot_mm.map_or_else(
                || "-".to_string(),
                |[x, y, z]| format!("{x:.0},{y:.0},{z:.0}"),
            );
            Row::new(vec![
                Cell::from(d.color.clone()).style(Style::default().fg(theme.class(&d.color))),
                Cell::from(format!("{:.0},{:.0}", d.pixel[0], d.pixel[1])),
                Cell::from(robot),
                Cell::from(format!("{:.0}", d.area_px)),
                Cell::from(format!("{:.1}", d.yaw_deg)),
                Cell::from(d.status.label()),
            ])
        })
        .collect();
    let widths = [
        Constraint::Length(7),
        Constraint::Length(10),
        Constraint::Length(13),
        Constraint::Length(8),
        Constraint::Length(6),
        Constraint::Min(8),
    ];
    frame.render_widget(
        Table::new(rows, widths)
            .header(header)
            .block(block(title, theme)),
        area,
    );
}
