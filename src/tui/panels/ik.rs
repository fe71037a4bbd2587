//! IK: every candidate for the last Cartesian target — the chosen one marked, the other
//! branches at its pitch with their verdicts, the best other usable ones, and a summary of why
//! the rest were rejected. The columns fit the panel's width ([`columns`]).

mod columns;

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
    let total = s.candidates.len();
    // The title in the longest form that fits inside the border's corners and padding.
    let room = usize::from(area.width.saturating_sub(4));
    let title = [
        format!(
            "IK · {} → ({x:.1}, {y:.1}, {z:.1}) mm · {total} candidates, {usable} usable",
            ik.label
        ),
        format!(
            "IK · {} → ({x:.0}, {y:.0}, {z:.0}) · {usable}/{total} usable",
            ik.label
        ),
        format!("IK · ({x:.0}, {y:.0}, {z:.0}) · {usable}/{total} usable"),
    ]
    .into_iter()
    .find(|t| t.chars().count() <= room)
    .unwrap_or_else(|| "IK".to_string());
    let block = block(title, theme);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let summary = match s.chosen_candidate() {
        Some(c) => format!(
            "* chosen: {} at pitch {:.2}; rejected: {}",
            c.branch,
            c.pitch_deg,
            rejection_summary(s)
        ),
        None => format!("unreachable; rejected: {}", rejection_summary(s)),
    };
    // The summary wraps onto a second line rather than being cut.
    let summary_rows = if summary.chars().count() > usize::from(inner.width) {
        2
    } else {
        1
    }
    .min(inner.height);
    let table_area = Rect {
        height: inner.height.saturating_sub(summary_rows),
        ..inner
    };
    let layout = columns::Layout::for_width(inner.width);
    let rows_available = usize::from(table_area.height).saturating_sub(1);
    let order = shown(s, rows_available);
    let rows: Vec<Row> = order
        .iter()
        .filter_map(|&i| s.candidates.get(i).map(|c| (i, c)))
        .map(|(i, c)| row(&layout, i, c, Some(i) == s.chosen, theme))
        .collect();
    let header = Row::new(layout.header()).style(theme.dim());
    let widths: Vec<Constraint> = layout
        .widths()
        .into_iter()
        .map(Constraint::Length)
        .chain(std::iter::once(Constraint::Min(layout.verdict_width)))
        .collect();
    frame.render_widget(
        Table::new(rows, widths).header(header).column_spacing(1),
        table_area,
    );
    let summary_area = Rect {
        y: table_area.y + table_area.height,
        height: summary_rows,
        ..inner
    };
    frame.render_widget(
        Paragraph::new(Line::styled(summary, theme.dim())).wrap(Wrap { trim: true }),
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
    layout: &columns::Layout,
    index: usize,
    c: &IkCandidate,
    chosen: bool,
    theme: &Theme,
) -> Row<'a> {
    let style = if chosen {
        theme.ok().add_modifier(ratatui::style::Modifier::BOLD)
    } else if c.rejected.is_some() {
        theme.dim()
    } else {
        ratatui::style::Style::default()
    };
    let marker = Cell::from(if chosen { "*" } else { " " });
    let cells = layout.cells(index, c).into_iter().map(Cell::from);
    Row::new(std::iter::once(marker).chain(cells).collect::<Vec<_>>()).style(style)
}
