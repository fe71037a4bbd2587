//! Calibration: the arm's calibration view by view — each view's index of all, its target
//! joint angles q1..q4, what its registration gave (frames, the fewest corners, RMS) or why
//! it is not used, and the running fit (offsets q1..q4 and the residual) beneath.

use super::block;
use crate::calibrate_arm::ViewRecord;
use crate::tui::calibration::CalibrationView;
use crate::tui::state::App;
use crate::tui::theme::Theme;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::Paragraph;

pub fn render(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let Some(c) = &app.calibration else {
        let key = app.keymap.key_for(crate::tui::action::KeyAction::Calibrate);
        frame.render_widget(
            Paragraph::new(format!("no calibration yet: {key} starts one"))
                .block(block("Calibration", theme)),
            area,
        );
        return;
    };
    let b = block(title(c), theme);
    let inner = b.inner(area);
    frame.render_widget(b, area);
    let mut lines = vec![Line::styled(
        format!(
            " {:>5} {:>6} {:>6} {:>6} {:>6}  {}",
            "view", "q1", "q2", "q3", "q4", "registration"
        ),
        theme.dim(),
    )];
    // The newest views when they do not all fit: header and fit line take two rows.
    let room = usize::from(inner.height).saturating_sub(2).max(1);
    let skip = c.views.len().saturating_sub(room);
    for r in c.views.iter().skip(skip) {
        let style = if r.missed.is_some() {
            theme.warn()
        } else {
            ratatui::style::Style::default()
        };
        lines.push(Line::styled(view_line(r, c.total), style));
    }
    lines.push(Line::styled(fit_line(c), theme.title()));
    frame.render_widget(Paragraph::new(lines), inner);
}

fn title(c: &CalibrationView) -> String {
    format!(
        "Calibration · view {}/{} · {}",
        c.views.len(),
        c.total,
        c.state
    )
}

/// ` 3/12   +4.0  +31.2 ...  3 fr, 54 corners, 0.21 px` (the survey pose is view 1).
fn view_line(r: &ViewRecord, total: usize) -> String {
    let [q1, q2, q3, q4, _] = r.joints_deg;
    let index = format!("{}/{total}", r.index + 1);
    let seen = match (&r.missed, r.corners, r.rms_px) {
        (Some(why), _, _) => format!("not used: {why}"),
        (None, Some(k), Some(rms)) => format!(
            "{} fr, {k} corners, {rms:.2} px{}",
            r.frames,
            if r.index == 0 {
                ", survey"
            } else if r.held_out {
                ", held out"
            } else {
                ""
            }
        ),
        _ => "…".to_string(),
    };
    format!(" {index:>5} {q1:>+6.1} {q2:>+6.1} {q3:>+6.1} {q4:>+6.1}  {seen}")
}

fn fit_line(c: &CalibrationView) -> String {
    match c.fit {
        Some(([b, s, e, w], rms)) => {
            format!(" fit: offsets {b:+.2} {s:+.2} {e:+.2} {w:+.2} deg, residual {rms:.2} px")
        }
        None => " fit: none yet (after the first view)".to_string(),
    }
}
