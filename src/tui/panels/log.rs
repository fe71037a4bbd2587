//! Log: timestamped events, newest at the bottom, long ones wrapped; scrolls back by entries.

use super::block;
use crate::tui::log::{Entry, Level, clock_text};
use crate::tui::state::App;
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

/// Width of `hh:mm:ss.d WRN `.
const PREFIX: usize = 15;

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let title = if app.log.scroll > 0 {
        format!("Log · {} back (End: newest)", app.log.scroll)
    } else {
        "Log".to_string()
    };
    let block = block(title, theme);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let height = usize::from(inner.height);
    let width = usize::from(inner.width);
    let entries = app.log.entries();
    let end = entries.len().saturating_sub(app.log.scroll);
    // Newest first until the panel is full, then put them in reading order.
    let mut lines: Vec<Line> = Vec::new();
    for entry in entries.range(..end).rev() {
        let mut block_lines = entry_lines(entry, width, theme);
        block_lines.reverse();
        lines.extend(block_lines);
        if lines.len() >= height {
            break;
        }
    }
    lines.truncate(height);
    lines.reverse();
    frame.render_widget(Paragraph::new(lines), inner);
}

fn style_of(level: Level, theme: &Theme) -> Style {
    match level {
        Level::Detail => theme.dim(),
        Level::Info => Style::default(),
        Level::Warn => theme.warn(),
        Level::Error => theme.error(),
    }
}

fn entry_lines<'a>(entry: &Entry, width: usize, theme: &Theme) -> Vec<Line<'a>> {
    let style = style_of(entry.level, theme);
    let text_width = width.saturating_sub(PREFIX).max(10);
    let chunks = wrap(&entry.text, text_width);
    chunks
        .into_iter()
        .enumerate()
        .map(|(i, chunk)| {
            let prefix = if i == 0 {
                format!("{} {} ", clock_text(entry.at_ms), entry.level.tag())
            } else {
                " ".repeat(PREFIX)
            };
            Line::from(vec![
                Span::styled(prefix, theme.dim()),
                Span::styled(chunk, style),
            ])
        })
        .collect()
}

/// Greedy word wrap by characters; words longer than a line are cut.
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut line = String::new();
    let mut len = 0;
    for word in text.split(' ') {
        let wlen = word.chars().count();
        if len > 0 && len + 1 + wlen > width {
            out.push(std::mem::take(&mut line));
            len = 0;
        }
        if len > 0 {
            line.push(' ');
            len += 1;
        }
        let mut rest: Vec<char> = word.chars().collect();
        while len + rest.len() > width {
            let take = width - len;
            let (head, tail) = rest.split_at(take);
            line.extend(head);
            out.push(std::mem::take(&mut line));
            len = 0;
            rest = tail.to_vec();
        }
        len += rest.len();
        line.extend(rest);
    }
    if !line.is_empty() || out.is_empty() {
        out.push(line);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn wraps_at_words_and_cuts_long_ones() {
        assert_eq!(wrap("aa bb cc", 5), ["aa bb", "cc"]);
        assert_eq!(wrap("abcdefgh", 3), ["abc", "def", "gh"]);
        assert_eq!(wrap("", 3), [""]);
    }
}
