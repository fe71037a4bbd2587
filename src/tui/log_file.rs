//! The console's log file: every log entry appended as it happens, and the loop's own notes
//! (start, stop, a terminal that could not be restored). The screen never gets them.

use super::log::clock_text;
use super::run::{ConsoleError, wall_ms};
use super::state::App;
use crate::files::FileKind;
use std::fs::File;
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// The log file: every log entry, appended, and the loop's own notes.
pub struct LogFile {
    file: File,
    cursor: u64,
}

impl LogFile {
    /// Refuses a path that is there but is not a regular file (a FIFO would take the log
    /// nowhere or block, a device is no log), before the console takes the terminal.
    pub fn check(path: &Path) -> Result<(), ConsoleError> {
        match std::fs::metadata(path) {
            Ok(meta) => regular(path, meta.file_type()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(source) => Err(ConsoleError::LogFile {
                path: path.to_path_buf(),
                source,
            }),
        }
    }

    /// Appends to the regular file at `path`, created (with its folder) if missing. The open
    /// does not block: should a FIFO have taken the name since [`LogFile::check`], it is
    /// refused on the open file.
    pub fn open(path: &Path) -> Result<LogFile, ConsoleError> {
        let err = |source| ConsoleError::LogFile {
            path: path.to_path_buf(),
            source,
        };
        LogFile::check(path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .custom_flags(nix::libc::O_NONBLOCK)
            .open(path)
            .map_err(err)?;
        regular(path, file.metadata().map_err(err)?.file_type())?;
        Ok(LogFile { file, cursor: 0 })
    }

    /// Appends the entries the file has not seen yet. A full disk must not stop the console.
    pub fn sync(&mut self, app: &App) {
        let (entries, next) = app.log.since(self.cursor);
        let mut text = String::new();
        for e in entries {
            text.push_str(&format!(
                "{} {:?} {}\n",
                clock_text(e.at_ms),
                e.level,
                e.text
            ));
        }
        self.cursor = next;
        if !text.is_empty() {
            let _ = self.file.write_all(text.as_bytes());
        }
    }

    pub fn note(&mut self, text: &str) {
        let _ = writeln!(self.file, "{} console {text}", clock_text(wall_ms()));
    }
}

fn regular(path: &Path, file_type: std::fs::FileType) -> Result<(), ConsoleError> {
    match FileKind::of(file_type) {
        None => Ok(()),
        Some(kind) => Err(ConsoleError::LogFile {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "{kind}, not a regular file: give the path of a regular file (or a new one)"
                ),
            ),
        }),
    }
}
