//! IK: every candidate for the last Cartesian target — the chosen one marked, the other
//! branches at its pitch with their verdicts, the best other usable ones, and a summary of why
//! the rest were rejected.

use super::block;
use crate::kinematics::IkCandidate;
use crate::tui::state::App;
use crate::tui::theme::Theme;
use crate::tui::update::rejection_summary;
use ratatui::Frame;
use ratatui::layout::{Constraint, Rect};
use ratatui::text::Line;
use ratatui::widgets::{Cell, Paragraph, Row, Table, Wrap};

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let Some(ik) = &app.ik else {
        let text = "No Cartesian target yet. The tool keys (w/s x, a/d y, +/- z) jog the tool \
                    point through IK; every candidate for the target then shows here.";
        frame.render_widget(
            Paragraph::new(text)
                .wrap(Wrap { trim: true })
                .block(block("IK", theme)),
            area,
        );
        return;
    };
    let s = &ik.solution;
    let [x, y, z] = s.target_mm;
    let usable = s.candidates.iter().filter(|c| c.is_usable()).count();
    let title = format!(
        "IK · {} → ({x:.1}, {y:.1}, {z:.1}) mm · {} candidates, {usable} usable",
        ik.label,
        s.candidates.len()
    );
    let block = block(title, theme);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let rows_available = usize::from(inner.height).saturating_sub(2);
    let order = shown(s, rows_available);
    // The fixed columns take 65 cells; a narrow verdict column gets the reason's kind only.
    let verdict_width = usize::from(inner.width).saturating_sub(65);
    let rows: Vec<Row> = order
        .iter()
        .filter_map(|&i| s.candidates.get(i).map(|c| (i, c)))
        .map(|(i, c)| row(i, c, Some(i) == s.chosen, verdict_width, theme))
        .collect();
    let header = Row::new([
        "", "#", "branch", "pitch", "q1", "q2", "q3", "q4", "err mm", "verdict",
    ])
    .style(theme.dim());
    let widths = [
        Constraint::Length(1),
        Constraint::Length(3),
        Constraint::Length(16),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Length(6),
        Constraint::Min(8),
    ];
    let table_area = Rect {
        height: inner.height.saturating_sub(1),
        ..inner
    };
    frame.render_widget(
        Table::new(rows, widths).header(header).column_spacing(1),
        table_area,
    );
    let summary = match s.chosen_candidate() {
        Some(c) => format!(
            "* chosen: {} at pitch {:.2}; rejected: {}",
            c.branch,
            c.pitch_deg,
            rejection_summary(s)
        ),
        None => format!("unreachable; rejected: {}", rejection_summary(s)),
    };
    let summary_area = Rect {
        y: inner.y + inner.height.saturating_sub(1),
        height: 1.min(inner.height),
        ..inner
    };
    frame.render_widget(
        Paragraph::new(Line::styled(summary, theme.dim())),
        summary_area,
    );
}

/// Which candidates to list, best first: the chosen one, the other branches at its pitch,
/// then the steepest other usable ones, then rejected ones nearest the chosen pitch.
fn shown(s: &crate::kinematics::IkSolution, rows: usize) -> Vec<usize> {
    let pitch = s.chosen_candidate().map_or(90.0, |c| c.pitch_deg);
    let mut out: Vec<usize> = s.chosen.into_iter().collect();
    let same_pitch = (0..s.candidates.len()).filter(|&i| {
        s.candidates
            .get(i)
            .is_some_and(|c| (c.pitch_deg - pitch).abs() < 1e-9)
    });
    out.extend(same_pitch.filter(|i| Some(*i) != s.chosen));
    let mut usable: Vec<usize> = (0..s.candidates.len())
        .filter(|i| !out.contains(i) && s.candidates.get(*i).is_some_and(IkCandidate::is_usable))
        .collect();
    let steep = |i: &usize| {
        s.candidates
            .get(*i)
            .map_or(f64::MAX, |c| (c.pitch_deg - 90.0).abs())
    };
    usable.sort_by(|a, b| steep(a).total_cmp(&steep(b)));
    out.extend(usable);
    let mut rejected: Vec<usize> = (0..s.candidates.len())
        .filter(|i| !out.contains(i))
        .collect();
    let near = |i: &usize| {
        s.candidates
            .get(*i)
            .map_or(f64::MAX, |c| (c.pitch_deg - pitch).abs())
    };
    rejected.sort_by(|a, b| near(a).total_cmp(&near(b)));
    out.extend(rejected);
    out.truncate(rows);
    out
}

fn row<'a>(
    index: usize,
    c: &IkCandidate,
    chosen: bool,
    verdict_width: usize,
    theme: &Theme,
) -> Row<'a> {
    let q = |k: usize| {
        c.joints_deg
            .and_then(|q| q.get(k).copied())
            .map_or_else(|| "-".to_string(), |v| format!("{v:.1}"))
    };
    let err = c
        .fk_error_mm
        .map_or_else(|| "-".to_string(), |e| format!("{e:.3}"));
    let verdict = match &c.rejected {
        None => "ok".to_string(),
        Some(r) => {
            let full = r.to_string();
            if full.chars().count() <= verdict_width {
                full
            } else {
                r.kind()
            }
        }
    };
    let style = if chosen {
        theme.ok().add_modifier(ratatui::style::Modifier::BOLD)
    } else if c.rejected.is_some() {
        theme.dim()
    } else {
        ratatui::style::Style::default()
    };
    Row::new(vec![
        Cell::from(if chosen { "*" } else { " " }),
        Cell::from(index.to_string()),
        Cell::from(c.branch.to_string()),
        Cell::from(format!("{:.2}", c.pitch_deg)),
        Cell::from(q(0)),
        Cell::from(q(1)),
        Cell::from(q(2)),
        Cell::from(q(3)),
        Cell::from(err),
        Cell::from(verdict),
    ])
    .style(style)
}
