//! Reads a config file through the guarded reader ([`crate::files`]): only a regular file of
//! at most [`MAX_FILE_BYTES`], UTF-8 with the line of the first bad byte named.

use super::error::ConfigError;
use super::locate::Position;
use crate::files::{FileError, Guard, read_text};
use std::path::Path;

/// The largest config file read, bytes. The shipped one is about 15 KB; this leaves room for
/// long comments and many colour classes while bounding what a wrong path can cost.
pub const MAX_FILE_BYTES: u64 = 1024 * 1024;

const CONFIG: Guard = Guard {
    wanted: "the path of a TOML config file",
    limit_bytes: MAX_FILE_BYTES,
};

/// The text of the config file at `path`.
pub fn read_source(path: &Path) -> Result<String, ConfigError> {
    read_text(path, CONFIG).map_err(|e| match e {
        FileError::NotRegular { file, kind, .. } => ConfigError::NotRegular { file, kind },
        FileError::TooLarge {
            file, limit_bytes, ..
        } => ConfigError::TooLarge { file, limit_bytes },
        FileError::NotUtf8 {
            file,
            line,
            column,
            source,
            ..
        } => ConfigError::NotUtf8 {
            file,
            position: Position { line, column },
            source,
        },
        FileError::Missing { file, source, .. }
        | FileError::SymlinkLoop { file, source, .. }
        | FileError::Io { file, source, .. } => ConfigError::Read { file, source },
        // Only a folder's listing says this; kept as a read error all the same.
        e @ FileError::NotAFolder { .. } => ConfigError::Read {
            file: e.file().to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        },
    })
}
