//! Live: the cubes the camera sees now (between the sort run's looks, while the arm stands) —
//! colour, pixel, robot-frame position, area, yaw — and whether the board pose that places
//! them came from this very frame. Apart from the run's tracked cubes (the Detections panel).

use super::block;
use crate::tui::state::App;
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::{Constraint, Rect};
use ratatui::style::Style;
use ratatui::widgets::{Cell, Paragraph, Row, Table, Wrap};

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let Some(live) = &app.live else {
        let text = if app.config.console.live_detect_hz == 0 {
            "Live detections are off (console.live_detect_hz = 0)."
        } else {
            "No live detections yet: they come from the camera's frames while the arm stands \
             and no sort run looks."
        };
        frame.render_widget(
            Paragraph::new(text)
                .style(theme.dim())
                .wrap(Wrap { trim: true })
                .block(block("Live", theme)),
            area,
        );
        return;
    };
    let pose = if live.pose_from_frame {
        format!("board: {} (this frame)", live.pose_source)
    } else {
        format!("board: {} (not from this frame)", live.pose_source)
    };
    let title = format!(
        "Live · {} cube(s) · {pose} · t={:.1} s",
        live.rows.len(),
        live.frame_ms as f64 / 1000.0
    );
    let header = Row::new(["colour", "pixel", "robot mm", "area px", "yaw"]).style(theme.dim());
    let rows: Vec<Row> = live
        .rows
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
            ])
        })
        .collect();
    let widths = [
        Constraint::Length(7),
        Constraint::Length(10),
        Constraint::Length(13),
        Constraint::Length(8),
        Constraint::Min(6),
    ];
    let style = if live.pose_from_frame {
        Style::default()
    } else {
        theme.warn()
    };
    frame.render_widget(
        Table::new(rows, widths)
            .header(header)
            .style(style)
            .block(block(title, theme)),
        area,
    );
}
