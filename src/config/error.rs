//! What can go wrong finding, reading and validating a config file, each case its own variant
//! with its cause kept (the `io::Error` itself, not its text).

use super::Position;
pub use crate::files::FileKind;
use std::fmt;
use std::path::PathBuf;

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

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// No candidate path held a file; `tried` lists them in search order.
    #[error("no config file found; tried {}", tried_list(.tried))]
    NotFound { tried: Vec<PathBuf> },
    #[error("{}: cannot read the config file: {source}", .file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A FIFO would block forever and a device may never end: only regular files are read.
    #[error("{}: {kind}, not a regular file: give the path of a TOML file", .file.display())]
    NotRegular { file: PathBuf, kind: FileKind },
    #[error(
        "{}: larger than {limit_bytes} bytes, too large for a config file",
        .file.display()
    )]
    TooLarge { file: PathBuf, limit_bytes: u64 },
    #[error(
        "{}:{}:{}: not valid UTF-8 (a config file is UTF-8 text)",
        .file.display(), .position.line, .position.column
    )]
    NotUtf8 {
        file: PathBuf,
        /// Where the first invalid byte stands.
        position: Position,
        #[source]
        source: std::str::Utf8Error,
    },
    /// The text is not TOML, does not fit the schema, or fails validation: every problem found.
    #[error("{}", issue_lines(.issues))]
    Invalid { issues: Vec<ConfigIssue> },
}

impl ConfigError {
    /// The located problems of an invalid file; empty for the other variants.
    pub fn issues(&self) -> &[ConfigIssue] {
        match self {
            ConfigError::Invalid { issues } => issues,
            _ => &[],
        }
    }
}

fn tried_list(tried: &[PathBuf]) -> String {
    tried
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn issue_lines(issues: &[ConfigIssue]) -> String {
    issues
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}
