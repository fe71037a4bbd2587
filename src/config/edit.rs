//! Changes chosen values of a config file in place, keeping every comment and every other byte.
//! Saving re-validates the result, keeps a `.bak` of the previous file and replaces the file
//! atomically (see [`super::save`] for links, hard links and read-only files), so a failed save
//! loses nothing.

use super::locate::{Segment, segments};
use super::save::{replace, target_of};
use super::{Config, read_source};
use crate::joint::Joint;
use std::path::{Path, PathBuf};

pub use super::edit_error::EditError;
pub use super::save::backup_path;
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

/// Edits the file (the target of a link, when it is one), validates the result, backs the old
/// text up as `<file>.bak` and puts the new text in place. Returns the path of the backup.
pub fn save(file: &Path, edits: &[Edit]) -> Result<PathBuf, EditError> {
    let target = target_of(file)?;
    let source = read_source(&target).map_err(EditError::Unreadable)?;
    let updated = apply(&source, file, edits)?;
    Config::parse(&updated, file).map_err(EditError::Invalid)?;
    replace(&target, &source, &updated)
}

/// Saves joint offsets (deg, two decimals) into `[joints.<name>].offset_deg`.
pub fn save_offsets(file: &Path, offsets: &[(Joint, f64)]) -> Result<PathBuf, EditError> {
    let edits: Vec<Edit> = offsets
        .iter()
        .map(|(joint, deg)| Edit::new(format!("joints.{}.offset_deg", joint.key()), *deg, 2))
        .collect();
    save(file, &edits)
}
