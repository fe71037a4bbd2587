//! Live: the cubes the camera sees now (between the sort run's looks, while the arm stands) —
//! colour, pixel, robot-frame position, area, yaw — and whether the board pose that places
//! them came from this very frame. Apart from the run's tracked cubes (the Detections panel).

use super::{block, cube_row};
use crate::tui::state::App;
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::widgets::{Paragraph, Row, Table, Wrap};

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
    let header = Row::new(cube_row::HEADER).style(theme.dim());
    let rows: Vec<Row> = live
        .rows
        .iter()
        .map(|d| {
            let seen = cube_row::Seen {
                color: &d.color,
                pixel: d.pixel,
                robot_mm: d.robot_mm,
                area_px: d.area_px,
                yaw_deg: d.yaw_deg,
            };
            Row::new(cube_row::cells(&seen, theme))
        })
        .collect();
    let style = if live.pose_from_frame {
        Style::default()
    } else {
        theme.warn()
    };
    frame.render_widget(
        Table::new(rows, cube_row::WIDTHS)
            .header(header)
            .style(style)
            .block(block(title, theme)),
        area,
    );
}
