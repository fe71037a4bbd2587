//! Why a change to the config file was refused or failed, and what was (not) written.

use super::{ConfigError, FileKind};
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum EditError {
    /// Reading the file failed before anything was changed.
    #[error("{0}")]
    Unreadable(#[source] ConfigError),
    #[error("{}: cannot {action}: {source}", .file.display())]
    Io {
        file: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {source}", .file.display())]
    Syntax {
        file: PathBuf,
        #[source]
        source: toml_edit::TomlError,
    },
    #[error("{}: {path}: no such key to change (add it by hand first)", .file.display())]
    MissingKey { file: PathBuf, path: String },
    #[error("{path}: {value} is not a finite number; nothing was written")]
    NotANumber { path: String, value: f64 },
    #[error(
        "{}: read-only (mode {mode:04o}): nothing was written; make it writable (chmod u+w) to save into it",
        .file.display()
    )]
    ReadOnly { file: PathBuf, mode: u32 },
    #[error(
        "{}: {kind}, not a regular file: the backup is written only over a regular file; nothing was written (move it away)",
        .file.display()
    )]
    BackupNotRegular { file: PathBuf, kind: FileKind },
    /// A hard-linked config is rewritten in place; this failed after the backup was written.
    #[error(
        "{}: cannot rewrite it in place ({links} hard links): {source}; the previous file is kept as {}",
        .file.display(), .backup.display()
    )]
    InPlace {
        file: PathBuf,
        links: u64,
        backup: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The edited file would no longer be a valid config: nothing was written.
    #[error("the change would make the config invalid, nothing was written:\n{0}")]
    Invalid(#[source] ConfigError),
}

impl EditError {
    /// The file or the change was refused as it is (read-only, a `.bak` that is no regular
    /// file, a key missing, a value or a result that is not valid): bad input, nothing written.
    /// The others failed while writing (a full disk).
    pub fn is_refusal(&self) -> bool {
        !matches!(self, EditError::Io { .. } | EditError::InPlace { .. })
    }
}
