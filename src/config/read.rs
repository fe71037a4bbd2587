//! Reads a config file defensively: only a regular file (a FIFO would block, `/dev/zero` never
//! ends), at most [`MAX_FILE_BYTES`], and UTF-8 with the line of the first bad byte named.

use super::error::{ConfigError, FileKind};
use super::position_of;
use std::io::Read;
use std::path::Path;

/// The largest config file read, bytes. The shipped one is about 15 KB; this leaves room for
/// long comments and many colour classes while bounding what a wrong path can cost.
pub const MAX_FILE_BYTES: u64 = 1024 * 1024;

fn kind_of(file_type: std::fs::FileType) -> Option<FileKind> {
    use std::os::unix::fs::FileTypeExt;
    if file_type.is_file() {
        None
    } else if file_type.is_dir() {
        Some(FileKind::Directory)
    } else if file_type.is_fifo() {
        Some(FileKind::Fifo)
    } else if file_type.is_char_device() {
        Some(FileKind::CharDevice)
    } else if file_type.is_block_device() {
        Some(FileKind::BlockDevice)
    } else if file_type.is_socket() {
        Some(FileKind::Socket)
    } else {
        Some(FileKind::Other)
    }
}

/// The text of the config file at `path`.
pub fn read_source(path: &Path) -> Result<String, ConfigError> {
    let read_error = |source| ConfigError::Read {
        file: path.to_path_buf(),
        source,
    };
    let not_regular = |kind| ConfigError::NotRegular {
        file: path.to_path_buf(),
        kind,
    };
    // Checked before opening: opening a FIFO for reading blocks until a writer appears.
    let meta = std::fs::metadata(path).map_err(read_error)?;
    if let Some(kind) = kind_of(meta.file_type()) {
        return Err(not_regular(kind));
    }
    let file = std::fs::File::open(path).map_err(read_error)?;
    // Checked again on the open file, in case the path changed in between.
    let meta = file.metadata().map_err(read_error)?;
    if let Some(kind) = kind_of(meta.file_type()) {
        return Err(not_regular(kind));
    }
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(ConfigError::TooLarge {
            file: path.to_path_buf(),
            limit_bytes: MAX_FILE_BYTES,
        });
    }
    String::from_utf8(bytes).map_err(|e| {
        let source = e.utf8_error();
        let valid = source.valid_up_to();
        // The valid prefix is text: locate the bad byte by it.
        let prefix = String::from_utf8_lossy(e.as_bytes().get(..valid).unwrap_or_default());
        ConfigError::NotUtf8 {
            file: path.to_path_buf(),
            position: position_of(&prefix, prefix.len()),
            source,
        }
    })
}
