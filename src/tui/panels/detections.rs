//! Detections: each cube the vision pipeline sees — colour, pixel, robot-frame position, area,
//! yaw — and where it is in the sort run. When there are more cubes than rows, the rows shown
//! follow the run: the cube being picked (else the next queued one) stays in view, and the
//! title says which rows are shown.

use super::{block, cube_row};
use crate::tui::engine::{DetectionRow, RowStatus};
use crate::tui::state::App;
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::{Constraint, Rect};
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
    let all = &engine.detections;
    // Inside the border, one row for the header.
    let visible = usize::from(area.height.saturating_sub(3));
    let shown = window(all, visible);
    let title = if shown.len() < all.len() {
        format!(
            "Detections · {} · rows {}–{}",
            all.len(),
            shown.start + 1,
            shown.end
        )
    } else {
        format!("Detections · {}", all.len())
    };
    let header = Row::new(cube_row::HEADER.into_iter().chain(["status"])).style(theme.dim());
    let rows: Vec<Row> = all
        .get(shown)
        .unwrap_or_default()
        .iter()
        .map(|d| {
            let seen = cube_row::Seen {
                color: &d.color,
                pixel: d.pixel,
                robot_mm: d.robot_mm,
                area_px: d.area_px,
                yaw_deg: d.yaw_deg,
            };
            let mut cells = cube_row::cells(&seen, theme);
            cells.push(Cell::from(d.status.label()));
            Row::new(cells)
        })
        .collect();
    let widths: Vec<Constraint> = cube_row::WIDTHS
        .into_iter()
        .chain([Constraint::Min(8)])
        .collect();
    frame.render_widget(
        Table::new(rows, widths)
            .header(header)
            .block(block(title, theme)),
        area,
    );
}

/// The rows that fit `visible`: all of them, or a window that keeps the run's focus (the cube
/// being picked or checked, else the next queued one) in view with the row before it.
pub fn window(rows: &[DetectionRow], visible: usize) -> std::ops::Range<usize> {
    if rows.len() <= visible {
        return 0..rows.len();
    }
    let busy = |d: &DetectionRow| matches!(d.status, RowStatus::Picking | RowStatus::Verified);
    let focus = rows
        .iter()
        .position(busy)
        .or_else(|| rows.iter().position(|d| d.status == RowStatus::Queued))
        .unwrap_or(0);
    let start = focus.saturating_sub(1).min(rows.len() - visible);
    start..start + visible
}

/// The panel's height for `rows` cubes: every row, the header and the border, at least
/// `min` and at most `max`.
pub fn height_for(rows: usize, min: u16, max: u16) -> u16 {
    let wanted = u16::try_from(rows).unwrap_or(u16::MAX).saturating_add(3);
    wanted.clamp(min, max.max(min))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(statuses: &[RowStatus]) -> Vec<DetectionRow> {
        statuses
            .iter()
            .map(|s| DetectionRow {
                color: "red".into(),
                pixel: [0.0, 0.0],
                robot_mm: None,
                area_px: 0.0,
                yaw_deg: 0.0,
                status: *s,
            })
            .collect()
    }

    #[test]
    fn the_window_follows_the_cube_being_picked() {
        use RowStatus::*;
        let r = rows(&[Placed, Placed, Placed, Placed, Picking, Queued]);
        assert_eq!(window(&r, 6), 0..6);
        assert_eq!(window(&r, 3), 3..6);
        let r = rows(&[Placed, Placed, Queued, Queued, Queued, Queued]);
        assert_eq!(window(&r, 3), 1..4);
        let r = rows(&[Queued; 6]);
        assert_eq!(window(&r, 5), 0..5);
        assert_eq!(window(&r, 0), 0..0);
    }

    #[test]
    fn the_panel_grows_with_its_rows_within_bounds() {
        assert_eq!(height_for(6, 5, 12), 9);
        assert_eq!(height_for(0, 5, 12), 5);
        assert_eq!(height_for(12, 5, 12), 12);
        assert_eq!(height_for(12, 5, 3), 5);
    }
}
