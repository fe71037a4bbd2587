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
    /// A key that may be left out of the file (it has a default, `joints.*.gain`): added at
    /// the end of its table when it is missing.
    pub insert: bool,
}

impl Edit {
    pub fn new(path: impl Into<String>, value: f64, decimals: usize) -> Self {
        Edit {
            path: path.into(),
            value,
            decimals,
            insert: false,
        }
    }

    /// As [`Edit::new`], for a key with a default that the file may not have yet.
    pub fn or_insert(path: impl Into<String>, value: f64, decimals: usize) -> Self {
        Edit {
            insert: true,
            ..Edit::new(path, value, decimals)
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
        let text = format!("{:.*}", edit.decimals, edit.value);
        let mut new: Value = text.parse().map_err(|_| missing())?;
        match value_at(doc.as_item_mut(), &edit.path) {
            Some(slot) => {
                *new.decor_mut() = slot.decor().clone();
                *slot = new;
            }
            None if edit.insert => {
                let (table, key) = table_for(doc.as_item_mut(), &edit.path).ok_or_else(missing)?;
                table.insert(key, Item::Value(new));
            }
            None => return Err(missing()),
        }
    }
    Ok(doc.to_string())
}

/// The table a `table.key` path (keys only) names and its last key, when the key is not there.
fn table_for<'a, 'p>(
    item: &'a mut Item,
    path: &'p str,
) -> Option<(&'a mut toml_edit::Table, &'p str)> {
    let (parents, key) = path.rsplit_once('.')?;
    let mut table = item.as_table_mut()?;
    for part in parents.split('.') {
        if part.contains('[') {
            return None;
        }
        table = table.get_mut(part)?.as_table_mut()?;
    }
    (!key.contains('[') && !table.contains_key(key)).then_some((table, key))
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

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "[joints.base]\noffset_deg = 0.0    # servo minus joint, deg\nmin_deg = -80.0\n\n[joints.elbow]\noffset_deg = 1.0\n";

    #[test]
    fn a_missing_key_with_a_default_is_added_to_its_table_and_nothing_else_changes() {
        let file = Path::new("x.toml");
        let out = apply(
            TEXT,
            file,
            &[
                Edit::or_insert("joints.base.gain", 1.0412, 4),
                Edit::or_insert("joints.elbow.offset_deg", 2.5, 2),
            ],
        )
        .unwrap();
        assert_eq!(
            out,
            "[joints.base]\noffset_deg = 0.0    # servo minus joint, deg\nmin_deg = -80.0\ngain = 1.0412\n\n[joints.elbow]\noffset_deg = 2.50\n"
        );
        // Without the permission, or where no table is: refused.
        assert!(matches!(
            apply(TEXT, file, &[Edit::new("joints.base.gain", 1.0, 2)]),
            Err(EditError::MissingKey { .. })
        ));
        assert!(matches!(
            apply(TEXT, file, &[Edit::or_insert("joints.wrist.gain", 1.0, 2)]),
            Err(EditError::MissingKey { .. })
        ));
    }
}
