//! The help overlay: every action and its keys, from the keymap in force.

use crate::tui::state::App;
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph};

const KEY_WIDTH: usize = 11;

pub fn render(frame: &mut Frame, app: &App, theme: &Theme) {
    let entries: Vec<(String, String)> = app
        .keymap
        .listing()
        .iter()
        .map(|(action, keys)| {
            let k: Vec<String> = keys.iter().map(ToString::to_string).collect();
            let k = if k.is_empty() {
                "-".to_string()
            } else {
                k.join(" ")
            };
            (k, action.describe())
        })
        .collect();
    let area = frame.area();
    let inner_height = usize::from(area.height.saturating_sub(3)).max(1);
    let columns = entries.len().div_ceil(inner_height).max(1);
    let rows = entries.len().div_ceil(columns);
    let col_width = usize::from(area.width.saturating_sub(2)) / columns;
    let mut lines = Vec::new();
    for r in 0..rows {
        let mut spans = Vec::new();
        for c in 0..columns {
            if let Some((keys, what)) = entries.get(c * rows + r) {
                let cell = format!("{keys:<KEY_WIDTH$} {what}");
                let cell: String = cell.chars().take(col_width.saturating_sub(1)).collect();
                spans.push(Span::styled(format!("{keys:<KEY_WIDTH$} "), theme.title()));
                let rest: String = cell.chars().skip(KEY_WIDTH + 1).collect();
                let pad = col_width.saturating_sub(KEY_WIDTH + 1);
                spans.push(Span::raw(format!("{rest:<pad$}")));
            }
        }
        lines.push(Line::from(spans));
    }
    lines.push(Line::styled(
        "y confirms a question · any key closes this help",
        theme.dim(),
    ));
    let height = (lines.len() as u16 + 2).min(area.height);
    let rect = Rect {
        x: area.x,
        y: area.y + (area.height - height) / 2,
        width: area.width,
        height,
    };
    frame.render_widget(Clear, rect);
    frame.render_widget(
        Paragraph::new(lines).block(super::block("Keys", theme)),
        rect,
    );
}
