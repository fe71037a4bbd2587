//! The rig description: loading with located errors, validation and comment-preserving edits.

pub mod console;
pub mod edit;
mod locate;
mod schema;
mod validate;

pub use locate::{Position, locate, path_at, position_of};
pub use schema::*;
pub use validate::{FIRMWARE_LIMIT_DEG, Problem, validate};

use std::fmt;
use std::path::{Path, PathBuf};

/// Default location, relative to the working directory.
pub const DEFAULT_PATH: &str = "config/visarm.toml";

/// One located problem: `file:line:column: key: message`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigIssue {
    pub file: PathBuf,
    pub position: Option<Position>,
    pub key: String,
    pub message: String,
}

impl fmt::Display for ConfigIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(p) = self.position {
            write!(f, ":{}:{}", p.line, p.column)?;
        }
        if self.key.is_empty() {
            write!(f, ": {}", self.message)
        } else {
            write!(f, ": {}: {}", self.key, self.message)
        }
    }
}

/// Everything wrong with a config file (at least one issue).
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub issues: Vec<ConfigIssue>,
}

impl std::error::Error for ConfigError {}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, issue) in self.issues.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{issue}")?;
        }
        Ok(())
    }
}

impl ConfigError {
    fn single(file: &Path, key: &str, message: String) -> Self {
        ConfigError {
            issues: vec![ConfigIssue {
                file: file.to_path_buf(),
                position: None,
                key: key.to_string(),
                message,
            }],
        }
    }
}

/// The shipped `config/visarm.toml`, for unit tests.
#[cfg(test)]
pub(crate) fn shipped() -> Config {
    Config::parse(
        include_str!("../../config/visarm.toml"),
        Path::new("config/visarm.toml"),
    )
    .expect("the shipped config is valid")
}

impl Config {
    /// Reads, parses and validates a config file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let source = std::fs::read_to_string(path).map_err(|e| {
            ConfigError::single(path, "", format!("cannot read the config file: {e}"))
        })?;
        Config::parse(&source, path)
    }

    /// Parses and validates config text; `file` only names it in errors.
    pub fn parse(source: &str, file: &Path) -> Result<Config, ConfigError> {
        let config: Config = toml::from_str(source).map_err(|e| ConfigError {
            issues: vec![ConfigIssue {
                file: file.to_path_buf(),
                position: e.span().map(|s| position_of(source, s.start)),
                key: e
                    .span()
                    .map(|s| path_at(source, s.start))
                    .unwrap_or_default(),
                message: e.message().trim().to_string(),
            }],
        })?;
        let problems = validate(&config);
        if problems.is_empty() {
            return Ok(config);
        }
        Err(ConfigError {
            issues: problems
                .into_iter()
                .map(|p| ConfigIssue {
                    file: file.to_path_buf(),
                    position: locate(source, &p.path),
                    key: p.path,
                    message: p.message,
                })
                .collect(),
        })
    }
}
