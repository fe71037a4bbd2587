//! Writes a changed config back to the file the user means, with the previous text kept as
//! `<file>.bak`:
//!
//! - a config that is a symbolic link is written through to its target (the file the user
//!   edits), and the link stays a link; the `.bak` goes beside the target;
//! - a read-only config (no write bit) is refused: somebody made it so on purpose;
//! - a `.bak` that is not a regular file (a link, a folder, a FIFO) is refused, and the backup
//!   itself is renamed into place, so it never writes through a name;
//! - a file with one name is replaced atomically (a temporary file beside it, flushed, renamed);
//! - a file with several hard links is rewritten in place, so that every name still shows the
//!   same file: a rename would leave the other names with the old values. The `.bak` is on
//!   disk before the first byte changes, so a crash midway loses nothing.

use super::edit_error::EditError;
use super::{ConfigError, FileKind};
use std::fs::{File, Metadata, Permissions};
use std::io::{Seek, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// The file a save writes: `file` itself, or the target of the link(s) it is.
pub fn target_of(file: &Path) -> Result<PathBuf, EditError> {
    std::fs::canonicalize(file).map_err(|source| {
        EditError::Unreadable(ConfigError::Read {
            file: file.to_path_buf(),
            source,
        })
    })
}

/// `config/visarm.toml` -> `config/visarm.toml.bak`.
pub fn backup_path(file: &Path) -> PathBuf {
    let mut name = file.as_os_str().to_owned();
    name.push(".bak");
    PathBuf::from(name)
}

/// Replaces the text of `target` (a resolved path, see [`target_of`]) by `new`, keeping `old`
/// (what it held) as the backup; returns the backup's path.
pub fn replace(target: &Path, old: &str, new: &str) -> Result<PathBuf, EditError> {
    let io = |action: &'static str| {
        move |source| EditError::Io {
            file: target.to_path_buf(),
            action,
            source,
        }
    };
    let meta = std::fs::symlink_metadata(target).map_err(io("look at the config file"))?;
    if meta.permissions().readonly() {
        return Err(EditError::ReadOnly {
            file: target.to_path_buf(),
            mode: meta.permissions().mode() & 0o7777,
        });
    }
    // Opening for writing asks the system whether this user may write it (root may write a
    // file without write bits, refused above). Nothing is truncated.
    let mut in_place = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(nix::libc::O_NOFOLLOW | nix::libc::O_NONBLOCK)
        .open(target)
        .map_err(io("open it for writing"))?;
    let backup = backup_path(target);
    check_backup(&backup)?;
    let dir = parent_of(target);
    write_renamed(dir, &backup, old.as_bytes(), &meta).map_err(|(action, source)| {
        EditError::Io {
            file: backup.clone(),
            action,
            source,
        }
    })?;
    if meta.nlink() > 1 {
        rewrite(&mut in_place, new.as_bytes()).map_err(|source| EditError::InPlace {
            file: target.to_path_buf(),
            links: meta.nlink(),
            backup: backup.clone(),
            source,
        })?;
    } else {
        drop(in_place);
        write_renamed(dir, target, new.as_bytes(), &meta).map_err(|(action, source)| {
            EditError::Io {
                file: target.to_path_buf(),
                action,
                source,
            }
        })?;
    }
    // The renames are durable once the folder is; a failure here loses nothing written.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(backup)
}

fn parent_of(file: &Path) -> &Path {
    file.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// A `.bak` is written only over nothing or over a regular file.
fn check_backup(backup: &Path) -> Result<(), EditError> {
    match std::fs::symlink_metadata(backup) {
        Ok(meta) => match FileKind::of(meta.file_type()) {
            None => Ok(()),
            Some(kind) => Err(EditError::BackupNotRegular {
                file: backup.to_path_buf(),
                kind,
            }),
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(EditError::Io {
            file: backup.to_path_buf(),
            action: "look at the backup",
            source,
        }),
    }
}

/// `bytes` into a new temporary file in `dir` with the config's mode and owner, flushed to
/// disk, then renamed to `to`: a rename replaces the name itself, never what it points at.
fn write_renamed(
    dir: &Path,
    to: &Path,
    bytes: &[u8],
    like: &Metadata,
) -> Result<(), (&'static str, std::io::Error)> {
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .map_err(|e| ("create a temporary file beside it", e))?;
    tmp.write_all(bytes)
        .map_err(|e| ("write the temporary file", e))?;
    let file = tmp.as_file();
    // The mode and owner of the config; a failure here only loses them, not data (an
    // ordinary user cannot give a file away).
    let _ = file.set_permissions(Permissions::from_mode(like.permissions().mode() & 0o7777));
    let _ = std::os::unix::fs::fchown(file, Some(like.uid()), Some(like.gid()));
    file.sync_all()
        .map_err(|e| ("flush the temporary file", e))?;
    tmp.persist(to)
        .map_err(|e| ("rename the new file into place", e.error))?;
    Ok(())
}

/// Overwrites the open file with `bytes` and cuts it to their length, then flushes it.
fn rewrite(file: &mut File, bytes: &[u8]) -> std::io::Result<()> {
    file.seek(std::io::SeekFrom::Start(0))?;
    file.write_all(bytes)?;
    file.set_len(bytes.len() as u64)?;
    file.sync_all()
}
