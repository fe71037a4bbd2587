//! `[console]`: the operator console's step sizes, pacing and key bindings. Every key binding
//! can be overridden; a binding that does not parse, or a key bound to two actions, is refused
//! with its key path like every other config problem.

use super::check::{Checker, Problem};
use crate::number_text::number;
use crate::time_scale;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Console {
    /// Joint jog steps `[`/`]` cycle through, deg.
    pub jog_steps_deg: Vec<f64>,
    /// Cartesian jog steps, mm (the same index as `jog_steps_deg`).
    pub cartesian_steps_mm: Vec<f64>,
    /// Offset-tuning steps, deg.
    pub offset_steps_deg: Vec<f64>,
    /// Simulator time scales the time-scale key cycles through, wall s per simulated s.
    pub time_scales: Vec<f64>,
    /// Most redraws per second.
    pub max_fps: u32,
    /// How often the console looks at the clock, the simulator's truth and the camera, ms.
    pub tick_ms: u64,
    /// Log entries kept on screen (the log file keeps everything).
    pub log_entries: usize,
    /// Frames per second the simulated camera renders for the console (0: no camera).
    pub camera_fps: u32,
    /// Live detections on the camera's frames while no sort run looks, per second (0: off).
    pub live_detect_hz: u32,
    pub keys: ConsoleKeys,
}

impl Default for Console {
    fn default() -> Self {
        Console {
            jog_steps_deg: vec![0.5, 1.0, 2.0, 5.0, 10.0],
            cartesian_steps_mm: vec![1.0, 2.0, 5.0, 10.0, 20.0],
            offset_steps_deg: vec![0.5, 1.0, 2.0],
            time_scales: vec![1.0, 0.5, 0.2, 0.1],
            max_fps: 25,
            tick_ms: 200,
            log_entries: 1000,
            camera_fps: 2,
            live_detect_hz: 2,
            keys: ConsoleKeys::default(),
        }
    }
}

/// Keys per action name, as the config gives them. An action not named keeps its defaults
/// ([`DEFAULT_KEYS`]); one that is named gets exactly the keys listed.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct ConsoleKeys {
    pub bindings: BTreeMap<String, Vec<String>>,
}

/// Action names and their default keys, in the order the help lists them.
pub const DEFAULT_KEYS: &[(&str, &[&str])] = &[
    ("help", &["?"]),
    ("quit", &["q"]),
    ("joint_1", &["1"]),
    ("joint_2", &["2"]),
    ("joint_3", &["3"]),
    ("joint_4", &["4"]),
    ("joint_5", &["5"]),
    ("joint_6", &["6"]),
    ("previous_joint", &["Up"]),
    ("next_joint", &["Down"]),
    ("minus", &["Left", "h"]),
    ("plus", &["Right", "l"]),
    ("smaller_step", &["["]),
    ("larger_step", &["]"]),
    ("x_plus", &["w"]),
    ("x_minus", &["s"]),
    ("y_plus", &["a"]),
    ("y_minus", &["d"]),
    ("z_plus", &["+"]),
    ("z_minus", &["-"]),
    ("gripper", &["g"]),
    ("home", &["H"]),
    ("survey", &["S"]),
    ("soft_stop", &["Space"]),
    ("tune_offsets", &["o"]),
    ("save_offsets", &["Ctrl-s"]),
    ("sort_step", &["n"]),
    ("sort_run", &["r"]),
    ("sort_pause", &["p"]),
    ("sort_abort", &["x"]),
    ("calibrate_arm", &["K"]),
    ("calibrate_abort", &["Esc"]),
    ("record", &["v"]),
    ("register", &["R"]),
    ("time_scale", &["t"]),
    ("resume_bus", &["u"]),
    ("connect", &["C"]),
    ("next_tab", &["Tab"]),
    ("log_older", &["PageUp"]),
    ("log_newer", &["PageDown"]),
    ("log_latest", &["End"]),
];

/// A key as the config names it: a character (case counts: `H` is shift-h) or a named key,
/// optionally with `Ctrl-` or `Alt-`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct KeyChord {
    pub key: NamedKey,
    pub ctrl: bool,
    pub alt: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NamedKey {
    Char(char),
    Left,
    Right,
    Up,
    Down,
    Space,
    Tab,
    BackTab,
    Enter,
    Esc,
    Backspace,
    PageUp,
    PageDown,
    Home,
    End,
    Insert,
    Delete,
    F(u8),
}

const NAMES: &[(&str, NamedKey)] = &[
    ("Left", NamedKey::Left),
    ("Right", NamedKey::Right),
    ("Up", NamedKey::Up),
    ("Down", NamedKey::Down),
    ("Space", NamedKey::Space),
    ("Tab", NamedKey::Tab),
    ("BackTab", NamedKey::BackTab),
    ("Enter", NamedKey::Enter),
    ("Esc", NamedKey::Esc),
    ("Backspace", NamedKey::Backspace),
    ("PageUp", NamedKey::PageUp),
    ("PageDown", NamedKey::PageDown),
    ("Home", NamedKey::Home),
    ("End", NamedKey::End),
    ("Insert", NamedKey::Insert),
    ("Delete", NamedKey::Delete),
];

impl KeyChord {
    /// Parses `h`, `H`, `?`, `Left`, `Space`, `F2`, `Ctrl-s`, `Alt-Left`.
    pub fn parse(text: &str) -> Result<KeyChord, String> {
        let mut rest = text;
        let (mut ctrl, mut alt) = (false, false);
        loop {
            if let Some(r) = rest.strip_prefix("Ctrl-").filter(|r| !r.is_empty()) {
                ctrl = true;
                rest = r;
            } else if let Some(r) = rest.strip_prefix("Alt-").filter(|r| !r.is_empty()) {
                alt = true;
                rest = r;
            } else {
                break;
            }
        }
        let mut chars = rest.chars();
        let key = match (chars.next(), chars.next()) {
            (Some(' '), None) => NamedKey::Space,
            (Some(c), None) if !c.is_control() => NamedKey::Char(c),
            _ => match NAMES.iter().find(|(n, _)| *n == rest) {
                Some((_, k)) => *k,
                None => match rest.strip_prefix('F').and_then(|n| n.parse::<u8>().ok()) {
                    Some(n) if (1..=12).contains(&n) => NamedKey::F(n),
                    _ => {
                        return Err(format!(
                            "'{text}' is not a key: use one character (h, H, ?), a name \
                             (Left, Right, Up, Down, Space, Tab, Enter, Esc, PageUp, PageDown, \
                             Home, End, F1..F12), optionally with Ctrl- or Alt-"
                        ));
                    }
                },
            },
        };
        Ok(KeyChord { key, ctrl, alt })
    }
}

impl fmt::Display for KeyChord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.ctrl {
            f.write_str("Ctrl-")?;
        }
        if self.alt {
            f.write_str("Alt-")?;
        }
        match self.key {
            NamedKey::Char(c) => write!(f, "{c}"),
            NamedKey::F(n) => write!(f, "F{n}"),
            NamedKey::Left => f.write_str("←"),
            NamedKey::Right => f.write_str("→"),
            NamedKey::Up => f.write_str("↑"),
            NamedKey::Down => f.write_str("↓"),
            other => {
                let name = NAMES
                    .iter()
                    .find(|(_, k)| *k == other)
                    .map_or("?", |(n, _)| *n);
                f.write_str(name)
            }
        }
    }
}

/// Ctrl-C always stops and quits; it cannot be bound to anything else.
pub const INTERRUPT: KeyChord = KeyChord {
    key: NamedKey::Char('c'),
    ctrl: true,
    alt: false,
};

/// The key that answers yes to the console's questions (save the offsets, quit while moving,
/// connect the arm): the question takes it with or without Ctrl or Alt, so no action may be
/// bound to it at all, or the `y` meant for a question that has not appeared yet would act.
pub const CONFIRM: char = 'y';

/// Everything wrong with `[console]`.
pub fn problems(console: &Console) -> Vec<Problem> {
    let mut c = Checker::default();
    let steps: [(&str, &[f64], f64, &str); 3] = [
        ("jog_steps_deg", &console.jog_steps_deg, 45.0, "deg"),
        (
            "cartesian_steps_mm",
            &console.cartesian_steps_mm,
            100.0,
            "mm",
        ),
        ("offset_steps_deg", &console.offset_steps_deg, 10.0, "deg"),
    ];
    for (key, list, max, unit) in steps {
        if list.is_empty() {
            c.fail(format!("console.{key}"), "give at least one value");
        }
        for (i, v) in list.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0 && *v <= max) {
                c.fail(
                    format!("console.{key}[{i}]"),
                    format!(
                        "{} is outside the allowed range (0, {max}] {unit}",
                        number(*v)
                    ),
                );
            }
        }
    }
    if console.time_scales.is_empty() {
        c.fail("console.time_scales", "give at least one value");
    }
    for (i, v) in console.time_scales.iter().enumerate() {
        if !time_scale::is_live(*v) {
            c.fail(
                format!("console.time_scales[{i}]"),
                time_scale::live_range_text(*v),
            );
        }
    }
    if console.jog_steps_deg.len() != console.cartesian_steps_mm.len() {
        c.fail(
            "console.cartesian_steps_mm",
            format!(
                "{} steps given but jog_steps_deg has {}: `[`/`]` step through both together",
                console.cartesian_steps_mm.len(),
                console.jog_steps_deg.len()
            ),
        );
    }
    c.count("console.max_fps", console.max_fps, 1, 60, "frames/s");
    c.count("console.tick_ms", console.tick_ms, 10, 1000, "ms");
    c.count(
        "console.log_entries",
        console.log_entries as u64,
        10,
        100_000,
        "entries",
    );
    c.count("console.camera_fps", console.camera_fps, 0, 30, "frames/s");
    c.count(
        "console.live_detect_hz",
        console.live_detect_hz,
        0,
        10,
        "detections/s",
    );
    for (action, keys) in &console.keys.bindings {
        let path = format!("console.keys.{action}");
        if !DEFAULT_KEYS.iter().any(|(a, _)| a == action) {
            let known: Vec<&str> = DEFAULT_KEYS.iter().map(|(a, _)| *a).collect();
            c.fail(
                path,
                format!("no such action; known actions: {}", known.join(", ")),
            );
            continue;
        }
        for key in keys {
            match KeyChord::parse(key) {
                Ok(chord) if chord == INTERRUPT => c.fail(
                    path.clone(),
                    "Ctrl-c always stops the arm and quits; bind another key",
                ),
                Ok(chord) if chord.key == NamedKey::Char(CONFIRM) => c.fail(
                    path.clone(),
                    format!(
                        "key '{key}': {CONFIRM} answers yes to the console's questions (save, \
                         quit, connect), with or without Ctrl or Alt; bind another key"
                    ),
                ),
                Ok(_) => {}
                Err(m) => c.fail(path.clone(), m),
            }
        }
    }
    // Conflicts are judged on what is in force: an override can collide with a default.
    let mut used: BTreeMap<KeyChord, &str> = BTreeMap::new();
    for (action, chords) in effective_bindings(&console.keys) {
        for chord in chords {
            if let Some(other) = used.insert(chord, action) {
                c.fail(
                    format!("console.keys.{action}"),
                    format!("key '{chord}' is already bound to console.keys.{other}"),
                );
            }
        }
    }
    c.into_problems()
}

/// The bindings in force: the defaults, with the config's entries replacing whole actions.
pub fn effective_bindings(keys: &ConsoleKeys) -> Vec<(&'static str, Vec<KeyChord>)> {
    DEFAULT_KEYS
        .iter()
        .map(|(action, defaults)| {
            let texts: Vec<String> = match keys.bindings.get(*action) {
                Some(list) => list.clone(),
                None => defaults.iter().map(|k| k.to_string()).collect(),
            };
            let chords = texts
                .iter()
                .filter_map(|t| KeyChord::parse(t).ok())
                .collect();
            (*action, chords)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_parse_with_modifiers_and_names() {
        let k = KeyChord::parse("Ctrl-s").unwrap();
        assert_eq!((k.key, k.ctrl, k.alt), (NamedKey::Char('s'), true, false));
        assert_eq!(KeyChord::parse("H").unwrap().key, NamedKey::Char('H'));
        assert_eq!(KeyChord::parse("Space").unwrap().key, NamedKey::Space);
        assert_eq!(KeyChord::parse("F2").unwrap().key, NamedKey::F(2));
        assert_eq!(KeyChord::parse("-").unwrap().key, NamedKey::Char('-'));
        assert_eq!(KeyChord::parse("Ctrl--").unwrap().key, NamedKey::Char('-'));
        assert!(KeyChord::parse("Lefty").is_err());
        assert!(KeyChord::parse("F13").is_err());
        assert!(KeyChord::parse("").is_err());
    }

    #[test]
    fn the_defaults_are_valid() {
        assert_eq!(problems(&Console::default()), vec![]);
    }

    #[test]
    fn a_key_bound_twice_or_an_unknown_action_is_refused() {
        let mut c = Console::default();
        c.keys.bindings.insert("home".into(), vec!["g".into()]);
        c.keys.bindings.insert("jump".into(), vec!["j".into()]);
        c.keys.bindings.insert("quit".into(), vec!["Ctrl-c".into()]);
        let p = problems(&c);
        let paths: Vec<&str> = p.iter().map(|p| p.path.as_str()).collect();
        assert!(paths.contains(&"console.keys.jump"), "{p:?}");
        assert!(paths.contains(&"console.keys.quit"), "{p:?}");
        assert!(
            p.iter().any(|p| p.message.contains("already bound")),
            "{p:?}"
        );
    }

    #[test]
    fn steps_must_be_positive_and_paired() {
        let c = Console {
            jog_steps_deg: vec![1.0, -2.0],
            ..Console::default()
        };
        let p = problems(&c);
        assert!(
            p.iter().any(|p| p.path == "console.jog_steps_deg[1]"),
            "{p:?}"
        );
        assert!(
            p.iter().any(|p| p.path == "console.cartesian_steps_mm"),
            "{p:?}"
        );
    }
}
