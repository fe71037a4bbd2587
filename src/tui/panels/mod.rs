//! One render function per panel, each pure: state in, widgets out.

pub mod calibration;
pub mod cube_row;
pub mod detections;
pub mod help;
pub mod ik;
pub mod joints;
pub mod live;
pub mod log;
pub mod map;
pub mod prompt;
pub mod status;

use super::theme::Theme;
use ratatui::text::Span;
use ratatui::widgets::{Block, BorderType};

/// A bordered block with the panel's title.
pub fn block<'a>(title: impl Into<String>, theme: &Theme) -> Block<'a> {
    Block::bordered()
        .border_type(BorderType::Plain)
        .title(Span::styled(format!(" {} ", title.into()), theme.title()))
}
