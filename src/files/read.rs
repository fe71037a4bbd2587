//! Reads a file defensively: only a regular file, opened without blocking (a FIFO swapped in
//! after the check cannot hang the open), checked again on the open file, and at most the
//! limit its use allows, so that a wrong path costs a line of error, never a hang or the
//! machine's memory.

use super::{FileError, FileKind};
use std::fs::File;
use std::io::Read;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// What one use of a file wants: named in every refusal, and the most it reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Guard {
    /// What to give instead, as the refusal says it: "a TOML config file".
    pub wanted: &'static str,
    /// The largest file read, bytes.
    pub limit_bytes: u64,
}

/// Opens `path` for reading if it is a regular file of at most `guard.limit_bytes`.
pub fn open_regular(path: &Path, guard: Guard) -> Result<File, FileError> {
    let wanted = guard.wanted;
    let not_regular = |kind| FileError::NotRegular {
        file: path.to_path_buf(),
        kind,
        wanted,
    };
    // Checked before opening: a device is never opened at all.
    let meta = std::fs::metadata(path).map_err(|e| FileError::from_io(path, wanted, "read", e))?;
    if let Some(kind) = FileKind::of(meta.file_type()) {
        return Err(not_regular(kind));
    }
    // O_NONBLOCK: should the path have become a FIFO since, opening it does not wait for a
    // writer. It changes nothing for a regular file.
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(nix::libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| FileError::from_io(path, wanted, "open", e))?;
    // Checked again on the open file, in case the path changed in between.
    let meta = file
        .metadata()
        .map_err(|e| FileError::from_io(path, wanted, "read", e))?;
    if let Some(kind) = FileKind::of(meta.file_type()) {
        return Err(not_regular(kind));
    }
    if meta.len() > guard.limit_bytes {
        return Err(too_large(path, guard));
    }
    Ok(file)
}

fn too_large(path: &Path, guard: Guard) -> FileError {
    FileError::TooLarge {
        file: path.to_path_buf(),
        limit_bytes: guard.limit_bytes,
        wanted: guard.wanted,
    }
}

/// The bytes of the regular file at `path`, at most `guard.limit_bytes` of them.
pub fn read_bytes(path: &Path, guard: Guard) -> Result<Vec<u8>, FileError> {
    let file = open_regular(path, guard)?;
    let mut bytes = Vec::new();
    // One byte more than allowed tells a file that grew since it was opened.
    file.take(guard.limit_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::from_io(path, guard.wanted, "read", e))?;
    if bytes.len() as u64 > guard.limit_bytes {
        return Err(too_large(path, guard));
    }
    Ok(bytes)
}

/// The text of the regular file at `path`: UTF-8, with the line and column of the first bad
/// byte named.
pub fn read_text(path: &Path, guard: Guard) -> Result<String, FileError> {
    String::from_utf8(read_bytes(path, guard)?).map_err(|e| {
        let source = e.utf8_error();
        let valid = e.as_bytes().get(..source.valid_up_to()).unwrap_or_default();
        // The valid prefix is text: count lines and characters in it.
        let prefix = String::from_utf8_lossy(valid);
        let line_start = prefix.rfind('\n').map_or(0, |i| i + 1);
        FileError::NotUtf8 {
            file: path.to_path_buf(),
            line: prefix.matches('\n').count() + 1,
            column: prefix.get(line_start..).unwrap_or_default().chars().count() + 1,
            wanted: guard.wanted,
            source,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: Guard = Guard {
        wanted: "a text file",
        limit_bytes: 16,
    };

    #[test]
    fn a_file_within_the_limit_is_read_and_one_over_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let ok = dir.path().join("ok.txt");
        std::fs::write(&ok, "0123456789abcdef").unwrap();
        assert_eq!(read_text(&ok, TEXT).unwrap(), "0123456789abcdef");
        let big = dir.path().join("big.txt");
        std::fs::write(&big, "0123456789abcdefg").unwrap();
        let err = read_bytes(&big, TEXT).unwrap_err();
        assert!(
            matches!(
                err,
                FileError::TooLarge {
                    limit_bytes: 16,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(
            err.to_string().contains("too large for a text file"),
            "{err}"
        );
    }

    #[test]
    fn a_bad_byte_is_located_by_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("latin1.txt");
        std::fs::write(&f, b"ab\ncd\xe9").unwrap();
        let err = read_text(&f, TEXT).unwrap_err();
        assert!(
            matches!(
                err,
                FileError::NotUtf8 {
                    line: 2,
                    column: 3,
                    ..
                }
            ),
            "{err:?}"
        );
    }

    #[test]
    fn missing_folder_and_device_say_what_they_are() {
        let err = read_bytes(Path::new("/no/such/file"), TEXT).unwrap_err();
        assert!(matches!(err, FileError::Missing { .. }), "{err:?}");
        let err = read_bytes(Path::new("/"), TEXT).unwrap_err();
        assert!(
            matches!(
                err,
                FileError::NotRegular {
                    kind: FileKind::Directory,
                    ..
                }
            ),
            "{err:?}"
        );
        let err = read_bytes(Path::new("/dev/zero"), TEXT).unwrap_err();
        assert!(
            matches!(
                err,
                FileError::NotRegular {
                    kind: FileKind::CharDevice,
                    ..
                }
            ),
            "{err:?}"
        );
    }
}
