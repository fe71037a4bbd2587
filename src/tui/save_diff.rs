//! The diff a save of the tuned offsets would make, worked out from the config file as it is
//! now (the prompt shows it before anything is written).

use crate::config::edit;
use crate::joint::Joint;
use std::path::Path;

/// One line of a save's diff: line number in the file, the old and the new text.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffLine {
    pub line: usize,
    /// The TOML table the line is in (`[joints.shoulder]`): `offset_deg` alone says little.
    pub table: Option<String>,
    pub old: String,
    pub new: String,
}

/// The lines a save would change, old and new, from the file as it is now.
pub fn save_diff(path: &Path, offsets: &[(Joint, f64)]) -> Result<Vec<DiffLine>, String> {
    // The guarded reader: a config swapped for a FIFO or a huge file is refused, not read.
    let source = crate::config::read_source(path).map_err(|e| e.to_string())?;
    let edits: Vec<edit::Edit> = offsets
        .iter()
        .map(|(j, deg)| edit::Edit::new(format!("joints.{}.offset_deg", j.key()), *deg, 2))
        .collect();
    let updated = edit::apply(&source, path, &edits).map_err(|e| e.to_string())?;
    Ok(line_diff(&source, &updated))
}

/// Changed lines of two texts with the same line structure (an edit changes values only),
/// each with the table header above it.
pub fn line_diff(old: &str, new: &str) -> Vec<DiffLine> {
    let mut table = None;
    let mut changed = Vec::new();
    for (i, (a, b)) in old.lines().zip(new.lines()).enumerate() {
        if let Some(header) = table_header(a) {
            table = Some(header);
        }
        if a != b {
            changed.push(DiffLine {
                line: i + 1,
                table: table.clone(),
                old: a.to_string(),
                new: b.to_string(),
            });
        }
    }
    changed
}

/// `[joints.shoulder]` (comment dropped) when the line opens a TOML table.
fn table_header(line: &str) -> Option<String> {
    let code = line.split('#').next().unwrap_or("").trim();
    (code.starts_with('[') && code.ends_with(']')).then(|| code.to_string())
}
