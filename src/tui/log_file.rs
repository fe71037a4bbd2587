//! The console's log file: every log entry appended as it happens, and the loop's own notes
//! (start, stop, a terminal that could not be restored). The screen never gets them.

use super::log::clock_text;
use super::run::{ConsoleError, wall_ms};
use super::state::App;
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// The log file: every log entry, appended, and the loop's own notes.
pub struct LogFile {
    file: File,
    cursor: u64,
}

impl LogFile {
    pub fn open(path: &Path) -> Result<LogFile, ConsoleError> {
        let err = |source| ConsoleError::LogFile {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(err)?;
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
