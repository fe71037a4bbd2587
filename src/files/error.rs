//! What can go wrong opening a file for one use: each case its own variant, the cause kept,
//! and every message one line that names the file and what that use wants.

use super::FileKind;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{}: no such file or folder: give {wanted}", .file.display())]
    Missing {
        file: PathBuf,
        wanted: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{}: a symbolic link that loops (or more than 40 links deep): give {wanted}",
        .file.display()
    )]
    SymlinkLoop {
        file: PathBuf,
        wanted: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a folder: give {wanted}", .file.display())]
    NotAFolder { file: PathBuf, wanted: &'static str },
    /// A FIFO would block forever and a device may never end: only regular files are read.
    #[error("{}: {kind}, not a regular file: give {wanted}", .file.display())]
    NotRegular {
        file: PathBuf,
        kind: FileKind,
        wanted: &'static str,
    },
    #[error(
        "{}: larger than {}, too large for {wanted}",
        .file.display(), size_text(*.limit_bytes)
    )]
    TooLarge {
        file: PathBuf,
        limit_bytes: u64,
        wanted: &'static str,
    },
    #[error(
        "{}:{line}:{column}: not valid UTF-8 ({wanted} is UTF-8 text)",
        .file.display()
    )]
    NotUtf8 {
        file: PathBuf,
        /// Where the first invalid byte stands, 1-based.
        line: usize,
        column: usize,
        wanted: &'static str,
        #[source]
        source: std::str::Utf8Error,
    },
    #[error("{}: cannot {action}: {source}", .file.display())]
    Io {
        file: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
}

impl FileError {
    /// The file it is about.
    pub fn file(&self) -> &std::path::Path {
        match self {
            FileError::Missing { file, .. }
            | FileError::SymlinkLoop { file, .. }
            | FileError::NotAFolder { file, .. }
            | FileError::NotRegular { file, .. }
            | FileError::TooLarge { file, .. }
            | FileError::NotUtf8 { file, .. }
            | FileError::Io { file, .. } => file,
        }
    }

    /// An error of `action` on `file`, sorted by its cause: a missing file and a link loop
    /// read as such rather than as an OS error number.
    pub(super) fn from_io(
        file: &std::path::Path,
        wanted: &'static str,
        action: &'static str,
        source: std::io::Error,
    ) -> FileError {
        let file = file.to_path_buf();
        match source.raw_os_error() {
            Some(nix::libc::ENOENT) => FileError::Missing {
                file,
                wanted,
                source,
            },
            Some(nix::libc::ELOOP) => FileError::SymlinkLoop {
                file,
                wanted,
                source,
            },
            Some(nix::libc::EISDIR) => FileError::NotRegular {
                file,
                kind: FileKind::Directory,
                wanted,
            },
            _ => FileError::Io {
                file,
                action,
                source,
            },
        }
    }
}

/// An error listing the folder `dir`: a missing folder, a file in its place and a link that
/// loops each say so.
pub fn listing_error(
    dir: &std::path::Path,
    wanted: &'static str,
    source: std::io::Error,
) -> FileError {
    if source.raw_os_error() == Some(nix::libc::ENOTDIR) {
        FileError::NotAFolder {
            file: dir.to_path_buf(),
            wanted,
        }
    } else {
        FileError::from_io(dir, wanted, "list the folder", source)
    }
}

/// `1 MiB`, `64 KiB`, else bytes.
pub fn size_text(bytes: u64) -> String {
    const KIB: u64 = 1024;
    const MIB: u64 = 1024 * 1024;
    if bytes >= MIB && bytes.is_multiple_of(MIB) {
        format!("{} MiB", bytes / MIB)
    } else if bytes >= KIB && bytes.is_multiple_of(KIB) {
        format!("{} KiB", bytes / KIB)
    } else {
        format!("{bytes} bytes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_in_binary_units() {
        assert_eq!(size_text(1024 * 1024), "1 MiB");
        assert_eq!(size_text(64 * 1024), "64 KiB");
        assert_eq!(size_text(1000), "1000 bytes");
    }
}
