//! Key presses to actions, from `[console.keys]` (validated when the config loads).

use super::action::KeyAction;
use crate::config::console::{Console, INTERRUPT, KeyChord, NamedKey, effective_bindings};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use std::collections::HashMap;

#[derive(Debug, Clone)]
pub struct KeyMap {
    by_key: HashMap<KeyChord, KeyAction>,
    /// Every action with its keys, in the help's order.
    listing: Vec<(KeyAction, Vec<KeyChord>)>,
}

impl KeyMap {
    pub fn from_config(console: &Console) -> KeyMap {
        let mut by_key = HashMap::new();
        let mut listing = Vec::new();
        for (name, chords) in effective_bindings(&console.keys) {
            let Some(action) = KeyAction::from_name(name) else {
                continue;
            };
            for chord in &chords {
                by_key.entry(*chord).or_insert(action);
            }
            listing.push((action, chords));
        }
        by_key.insert(INTERRUPT, KeyAction::Interrupt);
        listing.push((KeyAction::Interrupt, vec![INTERRUPT]));
        KeyMap { by_key, listing }
    }

    /// The action for a key press; releases and repeats of other kinds are not steps.
    pub fn action(&self, key: &KeyEvent) -> Option<KeyAction> {
        if key.kind == KeyEventKind::Release {
            return None;
        }
        self.by_key.get(&chord_of(key)?).copied()
    }

    pub fn listing(&self) -> &[(KeyAction, Vec<KeyChord>)] {
        &self.listing
    }

    /// The first key of an action, for hints (`?` for help).
    pub fn key_for(&self, action: KeyAction) -> String {
        self.listing
            .iter()
            .find(|(a, _)| *a == action)
            .and_then(|(_, k)| k.first())
            .map_or_else(|| "(unbound)".to_string(), ToString::to_string)
    }
}

/// The config's name for a key press. Shift is in the character itself (`H`).
pub fn chord_of(key: &KeyEvent) -> Option<KeyChord> {
    let named = match key.code {
        KeyCode::Char(' ') => NamedKey::Space,
        KeyCode::Char(c) => NamedKey::Char(c),
        KeyCode::Left => NamedKey::Left,
        KeyCode::Right => NamedKey::Right,
        KeyCode::Up => NamedKey::Up,
        KeyCode::Down => NamedKey::Down,
        KeyCode::Tab => NamedKey::Tab,
        KeyCode::BackTab => NamedKey::BackTab,
        KeyCode::Enter => NamedKey::Enter,
        KeyCode::Esc => NamedKey::Esc,
        KeyCode::Backspace => NamedKey::Backspace,
        KeyCode::PageUp => NamedKey::PageUp,
        KeyCode::PageDown => NamedKey::PageDown,
        KeyCode::Home => NamedKey::Home,
        KeyCode::End => NamedKey::End,
        KeyCode::Insert => NamedKey::Insert,
        KeyCode::Delete => NamedKey::Delete,
        KeyCode::F(n) => NamedKey::F(n),
        _ => return None,
    };
    Some(KeyChord {
        key: named,
        ctrl: key.modifiers.contains(KeyModifiers::CONTROL),
        alt: key.modifiers.contains(KeyModifiers::ALT),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::Joint;

    fn press(code: KeyCode, modifiers: KeyModifiers) -> KeyEvent {
        KeyEvent::new(code, modifiers)
    }

    #[test]
    fn defaults_map_the_issue_keys() {
        let m = KeyMap::from_config(&Console::default());
        let a = |c, m2| m.action(&press(c, m2));
        assert_eq!(
            a(KeyCode::Char('3'), KeyModifiers::NONE),
            Some(KeyAction::SelectJoint(Joint::Elbow))
        );
        assert_eq!(a(KeyCode::Left, KeyModifiers::NONE), Some(KeyAction::Minus));
        assert_eq!(
            a(KeyCode::Char('l'), KeyModifiers::NONE),
            Some(KeyAction::Plus)
        );
        assert_eq!(
            a(KeyCode::Char('H'), KeyModifiers::SHIFT),
            Some(KeyAction::Home)
        );
        assert_eq!(
            a(KeyCode::Char('h'), KeyModifiers::NONE),
            Some(KeyAction::Minus)
        );
        assert_eq!(
            a(KeyCode::Char('s'), KeyModifiers::CONTROL),
            Some(KeyAction::SaveOffsets)
        );
        assert_eq!(
            a(KeyCode::Char('s'), KeyModifiers::NONE),
            Some(KeyAction::Cartesian(super::super::action::Axis::X, -1))
        );
        assert_eq!(
            a(KeyCode::Char('c'), KeyModifiers::CONTROL),
            Some(KeyAction::Interrupt)
        );
        assert_eq!(
            a(KeyCode::Char(' '), KeyModifiers::NONE),
            Some(KeyAction::SoftStop)
        );
        assert_eq!(a(KeyCode::Char('Z'), KeyModifiers::SHIFT), None);
    }

    #[test]
    fn the_config_replaces_an_actions_keys() {
        let mut c = Console::default();
        c.keys.bindings.insert("home".into(), vec!["F5".into()]);
        let m = KeyMap::from_config(&c);
        assert_eq!(
            m.action(&press(KeyCode::F(5), KeyModifiers::NONE)),
            Some(KeyAction::Home)
        );
        assert_eq!(
            m.action(&press(KeyCode::Char('H'), KeyModifiers::SHIFT)),
            None
        );
    }
}
