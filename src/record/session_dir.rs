//! Where a session is written: a directory the recorder creates itself, or an existing empty
//! one that is not a link. Anything else (an old session, old files without a config, a link
//! to a folder, a file) is refused with the reason, so that no two sessions mix and nothing is
//! written outside the folder.

use super::error::RecordError;
use crate::files::{FileKind, create_dir_new};
use std::path::Path;

/// `dir` made ready for a new session: created (its parents too), or an existing empty
/// directory that is not a link.
pub(super) fn prepare(dir: &Path) -> Result<(), RecordError> {
    let io = |source| RecordError::Io {
        path: dir.to_path_buf(),
        source,
    };
    match std::fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
                std::fs::create_dir_all(parent).map_err(|source| RecordError::Io {
                    path: parent.to_path_buf(),
                    source,
                })?;
            }
            // Fails if something took the name meanwhile: then it is looked at again.
            match create_dir_new(dir) {
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => existing(dir),
                other => other.map_err(io),
            }
        }
        Err(e) => Err(io(e)),
        Ok(_) => existing(dir),
    }
}

/// An existing `dir` is used only when it is a directory, not a link, and empty.
fn existing(dir: &Path) -> Result<(), RecordError> {
    let path = dir.to_path_buf();
    // `rec/` with its trailing slash would be looked at through the link `rec`: the name
    // itself is what is checked.
    let name: std::path::PathBuf = dir.components().collect();
    let meta = std::fs::symlink_metadata(&name).map_err(|source| RecordError::Io {
        path: path.clone(),
        source,
    })?;
    let file_type = meta.file_type();
    if file_type.is_symlink() {
        return Err(RecordError::Link { path });
    }
    if !file_type.is_dir() {
        let what = FileKind::of(file_type).map_or_else(|| "a file".to_string(), |k| k.to_string());
        return Err(RecordError::NotADirectory { path, what });
    }
    if dir.join("config.toml").symlink_metadata().is_ok() {
        return Err(RecordError::Exists { path });
    }
    let entries = std::fs::read_dir(dir)
        .map_err(|source| RecordError::Io {
            path: path.clone(),
            source,
        })?
        .count();
    if entries > 0 {
        return Err(RecordError::NotEmpty { path, entries });
    }
    Ok(())
}
