//! A question in the middle of the screen: `y` answers yes (the connect key its own question
//! too), anything else no.

use crate::tui::action::KeyAction;
use crate::tui::save_diff::DiffLine;
use crate::tui::state::{App, Prompt};
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::{Clear, Paragraph, Wrap};

/// A save's diff, old line over new, each under its table.
fn diff_lines<'a>(app: &App, diff: &[DiffLine], theme: &Theme) -> Vec<Line<'a>> {
    let mut lines = vec![
        Line::raw(format!("Save to {}:", app.config_path.display())),
        Line::raw(""),
    ];
    for d in diff {
        if let Some(table) = &d.table {
            lines.push(Line::raw(format!("     {table}")));
        }
        if !d.old.is_empty() {
            lines.push(Line::styled(
                format!("{:>4} - {}", d.line, d.old),
                theme.error(),
            ));
        }
        lines.push(Line::styled(
            format!("{:>4} + {}", d.line, d.new),
            theme.ok(),
        ));
    }
    lines.push(Line::raw(""));
    lines.push(Line::raw(
        "Atomic write; the old file is kept as .bak; comments stay.",
    ));
    lines
}

pub fn render(frame: &mut Frame, app: &App, theme: &Theme) {
    let Some(prompt) = &app.prompt else {
        return;
    };
    let (title, mut lines) = match prompt {
        Prompt::Quit { reason } => (
            "Quit?",
            vec![Line::raw(format!("{reason}.")), Line::raw("")],
        ),
        Prompt::Save { diff, .. } => ("Save offsets?", diff_lines(app, diff, theme)),
        Prompt::SaveCalibration { diff } => {
            ("Write the calibration?", diff_lines(app, diff, theme))
        }
        Prompt::Calibrate { views } => (
            "Calibrate the arm?",
            vec![
                Line::raw(format!(
                    "The arm moves through {views} views around the survey pose, jaws open, \
                     and registers the board at each."
                )),
                Line::raw("The board must be empty. Nothing is written without a second y."),
                Line::raw(""),
            ],
        ),
        Prompt::Connect { port } => (
            "Connect the arm?",
            vec![
                Line::raw(format!(
                    "Opening {port} resets the Uno: every servo jumps to 0 deg, at once."
                )),
                Line::raw("Make sure the arm has room to do that."),
                Line::raw(""),
            ],
        ),
    };
    // The connect key answers its own question too.
    let yes = match prompt {
        Prompt::Connect { .. } => {
            let key = app.keymap.key_for(KeyAction::Connect);
            format!("y or {key}: yes    any other key: no")
        }
        _ => "y: yes    any other key: no".to_string(),
    };
    lines.push(Line::styled(yes, theme.title()));
    let area = frame.area();
    let width = area.width.min(100);
    let height = (lines.len() as u16 + 2).min(area.height);
    let rect = Rect {
        x: area.x + (area.width - width) / 2,
        y: area.y + (area.height - height) / 2,
        width,
        height,
    };
    frame.render_widget(Clear, rect);
    frame.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(super::block(title, theme)),
        rect,
    );
}
