//! The columns every list of cubes starts with — colour, pixel, robot mm, area, yaw — shared
//! by the run's tracked cubes (Detections) and what the camera sees now (Live).

use crate::tui::theme::Theme;
use ratatui::layout::Constraint;
use ratatui::style::Style;
use ratatui::widgets::Cell;

/// The header of the shared columns.
pub const HEADER: [&str; 5] = ["colour", "pixel", "robot mm", "area px", "yaw"];

/// Their widths (a panel adds its own columns after them).
pub const WIDTHS: [Constraint; 5] = [
    Constraint::Length(7),
    Constraint::Length(10),
    Constraint::Length(13),
    Constraint::Length(8),
    Constraint::Length(6),
];

/// One cube as it is seen.
pub struct Seen<'a> {
    pub color: &'a str,
    pub pixel: [f64; 2],
    /// Robot frame, mm; `None` without a board pose.
    pub robot_mm: Option<[f64; 3]>,
    pub area_px: f64,
    pub yaw_deg: f64,
}

/// The shared cells of one cube, the colour name in its class colour.
pub fn cells<'a>(cube: &Seen<'_>, theme: &Theme) -> Vec<Cell<'a>> {
    let robot = cube.robot_mm.map_or_else(
        || "-".to_string(),
        |[x, y, z]| format!("{x:.0},{y:.0},{z:.0}"),
    );
    vec![
        Cell::from(cube.color.to_string()).style(Style::default().fg(theme.class(cube.color))),
        Cell::from(format!("{:.0},{:.0}", cube.pixel[0], cube.pixel[1])),
        Cell::from(robot),
        Cell::from(format!("{:.0}", cube.area_px)),
        Cell::from(format!("{:.1}", cube.yaw_deg)),
    ]
}
