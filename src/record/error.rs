//! Why a recording could not start or go on: each cause with the path it concerns.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} already holds a recording: choose a new directory", path.display())]
    Exists { path: PathBuf },
    #[error(
        "{} is not empty ({entries} entries): a recording goes into a new directory or an empty one",
        path.display()
    )]
    NotEmpty { path: PathBuf, entries: usize },
    #[error(
        "{} is a symbolic link: a recording goes into a new directory or an empty one, never through a link",
        path.display()
    )]
    Link { path: PathBuf },
    #[error(
        "{} is {what}, not a directory: a recording goes into a new directory or an empty one",
        path.display()
    )]
    NotADirectory { path: PathBuf, what: String },
    #[error("cannot write frame {}: {message}", path.display())]
    Image { path: PathBuf, message: String },
}
