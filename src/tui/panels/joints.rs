//! Joints: per joint the commanded angle, its offset, the servo angle, the soft limits as a
//! gauge (● commanded, ○ where the simulated arm truly is); the FK tool pose beneath; and in
//! the bottom border the tuning gauge: how far the last registration put the camera from the
//! model, and the joint offset that would explain it.

use super::block;
use crate::joint::Joint;
use crate::tui::gauge::GaugeShown;
use crate::tui::state::{App, Mode, of};
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

/// Rows the panel needs: header, six joints, the tool line, two borders.
pub const HEIGHT: u16 = 10;

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let title = match app.mode {
        Mode::Jog => format!("Joints · jog {} deg", fmt_num(app.jog_step_deg())),
        Mode::Tune => format!(
            "Joints · OFFSET TUNING, step {} deg",
            fmt_num(app.offset_step_deg())
        ),
    };
    // A calibration under way: which view the arm is at.
    let title = match &app.calibration {
        Some(c) if c.active => format!("{title} · CALIBRATING view {}/{}", c.views.len(), c.total),
        _ => title,
    };
    let mut block = block(title, theme);
    if let Some(shown) = &app.gauge {
        let width = usize::from(area.width).saturating_sub(4);
        block = block.title_bottom(Span::styled(
            format!(" {} ", tuning_gauge(shown, width)),
            theme.title(),
        ));
    }
    let inner = block.inner(area);
    frame.render_widget(block, area);
    // Fixed columns take 50 cells; the gauge gets the rest.
    let gauge_width = usize::from(inner.width).saturating_sub(50).max(5);
    let mut lines = vec![Line::styled(
        format!(
            "  {:<11} {:>7} {:>7} {:>9}  limits (deg)",
            "joint", "angle", "offset", "servo"
        ),
        theme.dim(),
    )];
    for joint in Joint::ALL {
        lines.push(joint_line(app, joint, gauge_width, theme));
    }
    lines.push(tool_line(app, theme));
    frame.render_widget(Paragraph::new(lines), inner);
}

fn joint_line<'a>(app: &App, joint: Joint, gauge_width: usize, theme: &Theme) -> Line<'a> {
    let q = of(&app.commanded_deg, joint);
    let offset = app.offset_deg(joint);
    let unsaved = (offset - of(&app.saved_offsets_deg, joint)).abs() > 1e-9;
    let target_servo = app.servo_for(joint, q).round() as i64;
    let servo = match app.servo_reported(joint) {
        Some(s) if i64::from(s) == target_servo => format!("{s:+}"),
        Some(s) => format!("{s:+}>{target_servo:+}"),
        None => format!("?>{target_servo:+}"),
    };
    let selected = joint == app.selected;
    let marker = if selected { "▶ " } else { "  " };
    let row_style = if selected {
        theme.selected()
    } else {
        ratatui::style::Style::default()
    };
    let j = app.config.joints.get(joint);
    let truth = app
        .truth
        .as_ref()
        .and_then(|t| t.joints_deg.get(joint.index()).copied());
    let offset_text = format!("{offset:+7.2}{}", if unsaved { "*" } else { " " });
    let offset_style = if (app.mode == Mode::Tune && selected) || unsaved {
        theme.warn()
    } else {
        ratatui::style::Style::default()
    };
    Line::from(vec![
        Span::styled(format!("{marker}{:<11} {q:+7.1}", joint.key()), row_style),
        Span::styled(offset_text, offset_style),
        Span::raw(format!("{servo:>9}  ")),
        Span::raw(format!("{:>4.0} ", j.min_deg)),
        Span::raw(gauge(q, truth, j.min_deg, j.max_deg, gauge_width)),
        Span::raw(format!(" {:<4.0}", j.max_deg)),
    ])
}

/// `├────●──○───┤` over `width` cells.
pub fn gauge(value: f64, truth: Option<f64>, min: f64, max: f64, width: usize) -> String {
    let inner = width.saturating_sub(2).max(1);
    let cell = |v: f64| -> usize {
        let t = ((v - min) / (max - min)).clamp(0.0, 1.0);
        ((t * (inner - 1) as f64).round() as usize).min(inner - 1)
    };
    let mut cells = vec!['─'; inner];
    if let Some(t) = truth
        && let Some(c) = cells.get_mut(cell(t))
    {
        *c = '○';
    }
    if let Some(c) = cells.get_mut(cell(value)) {
        *c = '●';
    }
    format!("├{}┤", cells.into_iter().collect::<String>())
}

fn tool_line<'a>(app: &App, theme: &Theme) -> Line<'a> {
    let tool = app.tool();
    let p = tool.position_mm;
    let mut spans = vec![Span::raw(format!(
        "  tool x,y,z {:+.1} {:+.1} {:+.1} mm",
        p.x, p.y, p.z
    ))];
    if let Some(t) = &app.truth {
        let [x, y, z] = t.tool_mm;
        let off = ((x - p.x).powi(2) + (y - p.y).powi(2) + (z - p.z).powi(2)).sqrt();
        spans.push(Span::styled(
            format!("   true {x:+.1} {y:+.1} {z:+.1} (off {off:.1})"),
            theme.truth(),
        ));
    }
    Line::from(spans)
}

/// `gauge (live): 16.1 mm 3.0° · base +3.0° 100% · shoulder +2.9° 82%`, the joint that
/// explains most first, as many joints as fit in `width` cells.
pub fn tuning_gauge(shown: &GaugeShown, width: usize) -> String {
    let r = &shown.reading;
    let mut text = format!(
        "gauge ({}): {:.1} mm {:.1}°",
        shown.source, r.translation_mm, r.rotation_deg
    );
    let mut leans = r.joints.clone();
    leans.sort_by(|a, b| b.explained.total_cmp(&a.explained));
    for (i, l) in leans.iter().enumerate() {
        let arrow = if i == 0 { " → " } else { " · " };
        let part = format!(
            "{arrow}{} {:+.1}° {:.0}%",
            l.joint.key(),
            l.offset_change_deg,
            100.0 * l.explained
        );
        if text.chars().count() + part.chars().count() > width {
            break;
        }
        text.push_str(&part);
    }
    text
}

pub fn fmt_num(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}
