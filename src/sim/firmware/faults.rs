//! Faults of the simulated firmware, by name (`--faults silent,garble`) and as timed scenarios
//! in a TOML script:
//!
//! ```toml
//! [[event]]
//! at_ms = 1500              # device time since power-on, ms
//! fault = "silent"
//!
//! [[event]]
//! on_set = 3                # the 3rd accepted SET (COUNT=6), counted from power-on
//! fault = "reset-during-set"
//! ```

use serde::Deserialize;
use std::fmt;
use std::str::FromStr;

/// Named on the command line as `silent`, `reset-during-set`, `drop-ready`, `garble`, `stall`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// Stops answering after boot: input is ignored, nothing but boot banners is printed.
    Silent,
    /// The next SET browns the Uno out with its first step (a stalled servo's current): motion
    /// stops, the sketch restarts (channels to 0) and prints its `READY` banner.
    ResetDuringSet,
    /// The next SET moves but never reports `READY`.
    DropReady,
    /// Every reply line has a byte corrupted.
    Garble,
    /// Motion ten times slower than the timing model.
    Stall,
}

impl Fault {
    pub const ALL: [Fault; 5] = [
        Fault::Silent,
        Fault::ResetDuringSet,
        Fault::DropReady,
        Fault::Garble,
        Fault::Stall,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Fault::Silent => "silent",
            Fault::ResetDuringSet => "reset-during-set",
            Fault::DropReady => "drop-ready",
            Fault::Garble => "garble",
            Fault::Stall => "stall",
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown fault '{name}': use one of {}", Fault::ALL.map(Fault::name).join(", "))]
pub struct UnknownFault {
    pub name: String,
}

impl FromStr for Fault {
    type Err = UnknownFault;
    fn from_str(s: &str) -> Result<Self, UnknownFault> {
        Fault::ALL
            .into_iter()
            .find(|f| f.name() == s.trim())
            .ok_or_else(|| UnknownFault {
                name: s.trim().to_string(),
            })
    }
}

/// Why a fault script is refused.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("fault script: {}", .0.message().trim())]
    Toml(#[from] toml::de::Error),
    #[error("fault script: event[{index}].fault: {source}")]
    Fault {
        index: usize,
        #[source]
        source: UnknownFault,
    },
    #[error("fault script: event[{index}].on_set counts from 1")]
    OnSetZero { index: usize },
    #[error("fault script: event[{index}]: give exactly one of at_ms or on_set")]
    Trigger { index: usize },
}

/// The faults in effect. `reset-during-set` and `drop-ready` are one-shot: armed, they apply to
/// the next accepted SET and are then spent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Faults {
    pub silent: bool,
    pub reset_next_set: bool,
    pub drop_next_ready: bool,
    pub garble: bool,
    pub stall: bool,
}

impl Faults {
    pub fn none() -> Self {
        Faults::default()
    }

    /// Parses a comma-separated list of fault names; an empty string is no fault.
    pub fn parse_list(list: &str) -> Result<Faults, UnknownFault> {
        let mut faults = Faults::none();
        for name in list.split(',').filter(|s| !s.trim().is_empty()) {
            faults.arm(name.parse()?);
        }
        Ok(faults)
    }

    pub fn arm(&mut self, fault: Fault) {
        match fault {
            Fault::Silent => self.silent = true,
            Fault::ResetDuringSet => self.reset_next_set = true,
            Fault::DropReady => self.drop_next_ready = true,
            Fault::Garble => self.garble = true,
            Fault::Stall => self.stall = true,
        }
    }

    pub fn with(mut self, fault: Fault) -> Self {
        self.arm(fault);
        self
    }
}

/// When a scripted fault is armed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// At this device time since power-on, ms.
    AtMs(u64),
    /// When the n-th accepted SET (1-based) begins; it applies to that SET.
    OnSet(u32),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScenarioEvent {
    pub trigger: Trigger,
    pub fault: Fault,
}

/// A script of timed faults.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Scenario {
    pub events: Vec<ScenarioEvent>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScriptFile {
    #[serde(default)]
    event: Vec<ScriptEvent>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScriptEvent {
    at_ms: Option<u64>,
    on_set: Option<u32>,
    fault: String,
}

impl Scenario {
    pub fn from_toml(text: &str) -> Result<Scenario, ScriptError> {
        let file: ScriptFile = toml::from_str(text)?;
        let mut events = Vec::new();
        for (index, e) in file.event.into_iter().enumerate() {
            let fault: Fault = e
                .fault
                .parse()
                .map_err(|source| ScriptError::Fault { index, source })?;
            let trigger = match (e.at_ms, e.on_set) {
                (Some(ms), None) => Trigger::AtMs(ms),
                (None, Some(n)) if n >= 1 => Trigger::OnSet(n),
                (None, Some(_)) => return Err(ScriptError::OnSetZero { index }),
                _ => return Err(ScriptError::Trigger { index }),
            };
            events.push(ScenarioEvent { trigger, fault });
        }
        Ok(Scenario { events })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_names_and_refuses_unknown_ones() {
        let f = Faults::parse_list("silent, garble").unwrap();
        assert!(f.silent && f.garble && !f.stall && !f.reset_next_set && !f.drop_next_ready);
        assert_eq!(Faults::parse_list("").unwrap(), Faults::none());
        let e = Faults::parse_list("silent,bogus").unwrap_err();
        assert_eq!(e.name, "bogus");
        assert!(e.to_string().contains("reset-during-set"), "{e}");
    }

    #[test]
    fn parses_a_script() {
        let s = Scenario::from_toml("[[event]]\nat_ms = 1500\nfault = \"silent\"\n[[event]]\non_set = 3\nfault = \"drop-ready\"\n").unwrap();
        assert_eq!(
            s.events,
            vec![
                ScenarioEvent {
                    trigger: Trigger::AtMs(1500),
                    fault: Fault::Silent
                },
                ScenarioEvent {
                    trigger: Trigger::OnSet(3),
                    fault: Fault::DropReady
                },
            ]
        );
        assert!(matches!(
            Scenario::from_toml("[[event]]\nfault = \"silent\"\n"),
            Err(ScriptError::Trigger { index: 0 })
        ));
        assert!(matches!(
            Scenario::from_toml("[[event]]\nat_ms = 1\non_set = 1\nfault = \"silent\"\n"),
            Err(ScriptError::Trigger { index: 0 })
        ));
        assert!(matches!(
            Scenario::from_toml("[[event]]\non_set = 0\nfault = \"silent\"\n"),
            Err(ScriptError::OnSetZero { index: 0 })
        ));
        assert!(matches!(
            Scenario::from_toml("[[event]]\nat_ms = 1\nfault = \"smoke\"\n"),
            Err(ScriptError::Fault { index: 0, .. })
        ));
        assert!(matches!(
            Scenario::from_toml("[[event]]\nat_ms = 1\nfault = \"stall\"\ncolour = 1\n"),
            Err(ScriptError::Toml(_))
        ));
    }

    #[test]
    fn the_shipped_example_script_parses() {
        let s = Scenario::from_toml(include_str!(
            "../../../tests/scenarios/reset-on-second-set.toml"
        ))
        .unwrap();
        assert!(
            s.events
                .iter()
                .any(|e| e.trigger == Trigger::OnSet(2) && e.fault == Fault::ResetDuringSet)
        );
    }
}
