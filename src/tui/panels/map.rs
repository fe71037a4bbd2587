//! The workspace from above, robot frame: x up the screen (towards the board), y to the left.
//! The board outline, the bins, the reach circle, the commanded tool (+) and, on the
//! simulator, where the tool truly is (x) and the cubes as they lie.

use super::block;
use crate::tui::state::App;
use crate::tui::theme::Theme;
use nalgebra::Point3;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::Span;
use ratatui::widgets::canvas::{Canvas, Circle, Line as CanvasLine, Points};

/// What the view must show around the base, robot frame, mm: the board and the bins.
struct View {
    x_min: f64,
    x_max: f64,
    y_min: f64,
    y_max: f64,
}

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let block = block("Map · top view (x up, y left) + tool  x true", theme);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if inner.width < 4 || inner.height < 3 {
        return;
    }
    let board = crate::workspace::BoardGeometry::from_config(&app.config.board);
    let corners = board.outer_corners_robot();
    let view = view_of(app, &corners);
    // Canvas coordinates: (-y, x). A cell is about twice as tall as wide: keep mm square.
    let (w, h) = (f64::from(inner.width), f64::from(inner.height) * 2.0);
    let span_h = view.y_max - view.y_min;
    let span_v = view.x_max - view.x_min;
    let mm_per_unit = (span_h / w).max(span_v / h);
    let (cx, cy) = (
        -(view.y_min + view.y_max) / 2.0,
        (view.x_min + view.x_max) / 2.0,
    );
    let half_w = mm_per_unit * w / 2.0;
    let half_h = mm_per_unit * h / 2.0;
    let reach = reach_mm(app);
    let tool = app.tool().position_mm;
    let truth = app.truth.clone();
    let bins: Vec<(String, [f64; 3])> = app
        .config
        .bins
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    // The bins as wide as cubes drop into them: the simulator's truth when it runs, else the
    // planner's own drop radius (a real rig has no truth to draw).
    let bin_radius = app
        .config
        .sim
        .as_ref()
        .map_or(app.config.pick.bin_drop_radius_mm, |s| s.bin_radius_mm);
    let t = *theme;
    let canvas = Canvas::default()
        .marker(Marker::Braille)
        .x_bounds([cx - half_w, cx + half_w])
        .y_bounds([cy - half_h, cy + half_h])
        .paint(move |ctx| {
            ctx.draw(&Circle {
                x: 0.0,
                y: 0.0,
                radius: reach,
                color: t.color(Color::DarkGray),
            });
            for (a, b) in corners.iter().zip(corners.iter().cycle().skip(1)) {
                ctx.draw(&CanvasLine {
                    x1: -a.y,
                    y1: a.x,
                    x2: -b.y,
                    y2: b.x,
                    color: t.color(Color::White),
                });
            }
            for (name, p) in &bins {
                ctx.draw(&Circle {
                    x: -p[1],
                    y: p[0],
                    radius: bin_radius,
                    color: t.class(name),
                });
            }
            ctx.layer();
            ctx.draw(&Points {
                coords: &[(0.0, 0.0)],
                color: t.color(Color::Gray),
            });
            if let Some(truth) = &truth {
                for (color, [x, y]) in &truth.cubes {
                    let letter = color.chars().next().unwrap_or('?').to_string();
                    ctx.print(
                        -y,
                        *x,
                        Span::styled(letter, Style::default().fg(t.class(color))),
                    );
                }
            }
            for (name, p) in &bins {
                let label = name.chars().next().unwrap_or('?').to_ascii_uppercase();
                ctx.print(
                    -p[1],
                    p[0],
                    Span::styled(format!("{label}"), Style::default().fg(t.class(name))),
                );
            }
            if let Some(truth) = &truth {
                let [x, y, _] = truth.tool_mm;
                ctx.print(-y, x, Span::styled("x", t.truth()));
            }
            ctx.print(-tool.y, tool.x, Span::styled("+", t.title()));
        });
    frame.render_widget(canvas, inner);
}

/// The board, the bins and the base, with a margin.
fn view_of(app: &App, corners: &[Point3<f64>; 4]) -> View {
    let mut v = View {
        x_min: 0.0,
        x_max: 0.0,
        y_min: 0.0,
        y_max: 0.0,
    };
    let mut include = |x: f64, y: f64| {
        v.x_min = v.x_min.min(x);
        v.x_max = v.x_max.max(x);
        v.y_min = v.y_min.min(y);
        v.y_max = v.y_max.max(y);
    };
    for c in corners {
        include(c.x, c.y);
    }
    for p in app.config.bins.values() {
        include(p[0], p[1]);
    }
    const MARGIN_MM: f64 = 60.0;
    View {
        x_min: v.x_min - MARGIN_MM,
        x_max: v.x_max + MARGIN_MM,
        y_min: v.y_min - MARGIN_MM,
        y_max: v.y_max + MARGIN_MM,
    }
}

/// Farthest horizontal reach of the tool point: the links stretched out flat, from the DH table.
fn reach_mm(app: &App) -> f64 {
    let r = &app.arm.chain.rows;
    r.iter().map(|row| row.a_mm).sum::<f64>() + r.get(4).map_or(0.0, |row| row.d_mm)
}
