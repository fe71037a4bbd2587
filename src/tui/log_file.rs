//! The console's log file: every log entry appended as it happens, and the loop's own notes
//! (start, stop, a terminal that could not be restored). The screen never gets them.

use super::error::ConsoleError;
use super::log::{date_time_text, wall_ms};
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
                date_time_text(e.at_ms),
                e.level,
                e.text
            ));
        }
        self.cursor = next;
        if !text.is_empty() {
            let _ = self.file.write_all(text.as_bytes());
        }
    }

    /// The last line of a session: the terminal is back, and where the arm last said it stood
    /// (the servo angles of the last `GET` read-back the console heard).
    pub fn stopped(&mut self, app: &App) {
        let at = match app.pose {
            Some(pose) => format!(
                "the arm stopped at servo angles {} deg",
                pose.map(|d| d.to_string()).join(",")
            ),
            None => "the arm's pose was never read back".to_string(),
        };
        self.note(&format!("stopped; terminal restored; {at}"));
    }

    pub fn note(&mut self, text: &str) {
        let _ = writeln!(self.file, "{} console {text}", date_time_text(wall_ms()));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::state::BackendKind;

    #[test]
    fn the_last_line_says_where_the_arm_stopped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("console.log");
        let mut app = App::new(
            crate::config::shipped(),
            "config/visarm.toml".into(),
            BackendKind::Sim { time_scale: 1.0 },
            0,
        );
        let mut log = LogFile::open(&path).unwrap();
        log.stopped(&app);
        app.pose = Some([-6, 29, 77, 90, -10, 40]);
        log.stopped(&app);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("the arm's pose was never read back"),
            "{text}"
        );
        assert!(
            text.contains(
                "stopped; terminal restored; the arm stopped at servo angles -6,29,77,90,-10,40 deg"
            ),
            "{text}"
        );
    }

    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("console.log");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let err = LogFile::open(&fifo).err().expect("a FIFO is refused");
        assert!(
            err.to_string().contains("a named pipe, not a regular file"),
            "{err}"
        );
    }
}
