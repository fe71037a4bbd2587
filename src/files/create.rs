//! Creates files and folders under new names only. `O_CREAT | O_EXCL` fails on any name that
//! is already taken, a symbolic link included (dangling or not: the link is never followed),
//! and `O_NOFOLLOW` says the same again; so nothing is ever written through a link planted
//! where a new file is to go. Where an output may be written again ([`write_replacing`]), the
//! new file is written beside it and renamed over the name: a rename replaces a link, it never
//! writes into what the link points at.

use std::fs::File;
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// A new file at `path`, for writing; an error (`AlreadyExists`) when the name is taken.
pub fn create_new(path: &Path) -> std::io::Result<File> {
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(nix::libc::O_NOFOLLOW)
        .open(path)
}

/// A new folder at `path` (its parent must exist); an error when the name is taken.
pub fn create_dir_new(path: &Path) -> std::io::Result<()> {
    std::fs::create_dir(path)
}

/// `bytes` as the file at `path`, replacing whatever has that name (a link too, never its
/// target): written to a temporary file in the same folder, flushed, renamed into place.
pub fn write_replacing(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map(|_| ()).map_err(|e| e.error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planted_link_is_never_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let link = dir.path().join("new.png");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        let err = create_new(&link).unwrap_err();
        assert_eq!(err.kind(), std::io::ErrorKind::AlreadyExists);
        let dangling = dir.path().join("dangling");
        std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).unwrap();
        assert!(create_new(&dangling).is_err());
        assert!(!dir.path().join("nowhere").exists());
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    }

    #[test]
    fn replacing_a_link_replaces_the_link_not_its_target() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let link = dir.path().join("frame.png");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        write_replacing(&link, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        assert!(
            !std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&link).unwrap(), "new");
        write_replacing(&link, b"again").unwrap();
        assert_eq!(std::fs::read_to_string(&link).unwrap(), "again");
    }
}
