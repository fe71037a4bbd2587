//! Changes chosen values of a config file in place, keeping every comment and every other byte.
//! Saving re-validates the result, keeps a `.bak` of the previous file and replaces the file
//! atomically, so a failed save loses nothing.

use super::locate::{Segment, segments};
use super::{Config, ConfigError, read_source};
use crate::joint::Joint;
use std::io::Write;
use std::path::{Path, PathBuf};
use toml_edit::{DocumentMut, Item, Value};

/// Set the number at `path` (`joints.base.offset_deg`, `camera.distortion[1]`) to `value`,
/// written with `decimals` digits after the point.
#[derive(Debug, Clone, PartialEq)]
pub struct Edit {
    pub path: String,
    pub value: f64,
    pub decimals: usize,
}

impl Edit {
    pub fn new(path: impl Into<String>, value: f64, decimals: usize) -> Self {
        Edit {
            path: path.into(),
            value,
            decimals,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum EditError {
    /// Reading the file failed before anything was changed.
    #[error("{0}")]
    Unreadable(#[source] ConfigError),
    #[error("{}: cannot {action}: {source}", .file.display())]
    Io {
        file: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {source}", .file.display())]
    Syntax {
        file: PathBuf,
        #[source]
        source: toml_edit::TomlError,
    },
    #[error("{}: {path}: no such key to change (add it by hand first)", .file.display())]
    MissingKey { file: PathBuf, path: String },
    #[error("{path}: {value} is not a finite number; nothing was written")]
    NotANumber { path: String, value: f64 },
    /// The edited file would no longer be a valid config: nothing was written.
    #[error("the change would make the config invalid, nothing was written:\n{0}")]
    Invalid(#[source] ConfigError),
}

/// Applies `edits` to config text. Only the edited values change; their comments stay.
pub fn apply(source: &str, file: &Path, edits: &[Edit]) -> Result<String, EditError> {
    let mut doc: DocumentMut =
        source
            .parse()
            .map_err(|e: toml_edit::TomlError| EditError::Syntax {
                file: file.to_path_buf(),
                source: e,
            })?;
    for edit in edits {
        if !edit.value.is_finite() {
            return Err(EditError::NotANumber {
                path: edit.path.clone(),
                value: edit.value,
            });
        }
        let missing = || EditError::MissingKey {
            file: file.to_path_buf(),
            path: edit.path.clone(),
        };
        let slot = value_at(doc.as_item_mut(), &edit.path).ok_or_else(missing)?;
        let text = format!("{:.*}", edit.decimals, edit.value);
        let mut new: Value = text.parse().map_err(|_| missing())?;
        *new.decor_mut() = slot.decor().clone();
        *slot = new;
    }
    Ok(doc.to_string())
}

fn value_at<'a>(item: &'a mut Item, path: &str) -> Option<&'a mut Value> {
    item_value(item, &segments(path)).filter(|v| v.is_float() || v.is_integer())
}

fn item_value<'a>(item: &'a mut Item, path: &[Segment<'_>]) -> Option<&'a mut Value> {
    match (item, path.split_first()) {
        (Item::Value(v), _) => value_value(v, path),
        (Item::Table(t), Some((Segment::Key(k), rest))) => item_value(t.get_mut(k)?, rest),
        (Item::ArrayOfTables(a), Some((Segment::Index(i), rest))) => match rest.split_first()? {
            (Segment::Key(k), rest) => item_value(a.get_mut(*i)?.get_mut(k)?, rest),
            _ => None,
        },
        _ => None,
    }
}

fn value_value<'a>(value: &'a mut Value, path: &[Segment<'_>]) -> Option<&'a mut Value> {
    match path.split_first() {
        None => Some(value),
        Some((Segment::Key(k), rest)) => {
            value_value(value.as_inline_table_mut()?.get_mut(k)?, rest)
        }
        Some((Segment::Index(i), rest)) => value_value(value.as_array_mut()?.get_mut(*i)?, rest),
    }
}

/// Edits the file, validates the result, backs the old file up as `<file>.bak` and renames the
/// new text into place. Returns the path of the backup.
pub fn save(file: &Path, edits: &[Edit]) -> Result<PathBuf, EditError> {
    let io = |action: &'static str| {
        move |source| EditError::Io {
            file: file.to_path_buf(),
            action,
            source,
        }
    };
    let source = read_source(file).map_err(EditError::Unreadable)?;
    let updated = apply(&source, file, edits)?;
    Config::parse(&updated, file).map_err(EditError::Invalid)?;

    let dir = file
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp =
        tempfile::NamedTempFile::new_in(dir).map_err(io("create a temporary file beside it"))?;
    tmp.write_all(updated.as_bytes())
        .map_err(io("write the temporary file"))?;
    tmp.as_file()
        .sync_all()
        .map_err(io("flush the temporary file"))?;
    if let Ok(meta) = std::fs::metadata(file) {
        // Keep the file's permissions; a failure here only loses the mode, not data.
        let _ = std::fs::set_permissions(tmp.path(), meta.permissions());
    }
    let backup = backup_path(file);
    std::fs::copy(file, &backup).map_err(io("write the .bak backup"))?;
    tmp.persist(file).map_err(|e| EditError::Io {
        file: file.to_path_buf(),
        action: "replace the config file",
        source: e.error,
    })?;
    Ok(backup)
}

/// `config/visarm.toml` -> `config/visarm.toml.bak`.
pub fn backup_path(file: &Path) -> PathBuf {
    let mut name = file.as_os_str().to_owned();
    name.push(".bak");
    PathBuf::from(name)
}

/// Saves joint offsets (deg, two decimals) into `[joints.<name>].offset_deg`.
pub fn save_offsets(file: &Path, offsets: &[(Joint, f64)]) -> Result<PathBuf, EditError> {
    let edits: Vec<Edit> = offsets
        .iter()
        .map(|(joint, deg)| Edit::new(format!("joints.{}.offset_deg", joint.key()), *deg, 2))
        .collect();
    save(file, &edits)
}
