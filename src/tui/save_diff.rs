//! The diff a save of the tuned offsets (or of a calibration) would make, worked out from the
//! config file as it is now (the prompt shows it before anything is written).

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

/// The lines a calibration's write would change (its edits may add a key the file lacks:
/// such a line shows with an empty old text).
pub fn edits_diff(path: &Path, edits: &[edit::Edit]) -> Result<Vec<DiffLine>, String> {
    let source = crate::config::read_source(path).map_err(|e| e.to_string())?;
    let updated = edit::apply(&source, path, edits).map_err(|e| e.to_string())?;
    if source.lines().count() == updated.lines().count() {
        return Ok(line_diff(&source, &updated));
    }
    Ok(inserted_diff(&source, &updated))
}

/// Changed and added lines of `new` against `old` by their longest common subsequence: a
/// line of `new` outside it is shown against the `old` line it took the place of (or none).
fn inserted_diff(old: &str, new: &str) -> Vec<DiffLine> {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    // lcs[i][j]: the common subsequence's length of a[i..] and b[j..].
    let mut lcs = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, x) in a.iter().enumerate().rev() {
        for (j, y) in b.iter().enumerate().rev() {
            let here = if x == y {
                1 + lcs
                    .get(i + 1)
                    .and_then(|r| r.get(j + 1))
                    .copied()
                    .unwrap_or(0)
            } else {
                let down = lcs.get(i + 1).and_then(|r| r.get(j)).copied().unwrap_or(0);
                let right = lcs.get(i).and_then(|r| r.get(j + 1)).copied().unwrap_or(0);
                down.max(right)
            };
            if let Some(cell) = lcs.get_mut(i).and_then(|r| r.get_mut(j)) {
                *cell = here;
            }
        }
    }
    let at = |i: usize, j: usize| lcs.get(i).and_then(|r| r.get(j)).copied().unwrap_or(0);
    // The edit script: old lines dropped, new lines taken, in order.
    let (mut i, mut j) = (0, 0);
    let mut dropped: Vec<&str> = Vec::new();
    let mut table = None;
    let mut out = Vec::new();
    while i < a.len() || j < b.len() {
        let (x, y) = (a.get(i).copied(), b.get(j).copied());
        match (x, y) {
            (Some(x), Some(y)) if x == y => {
                dropped.clear();
                if let Some(h) = table_header(y) {
                    table = Some(h);
                }
                i += 1;
                j += 1;
            }
            (Some(x), Some(_)) if at(i + 1, j) >= at(i, j + 1) => {
                dropped.push(x);
                i += 1;
            }
            (Some(x), None) => {
                dropped.push(x);
                i += 1;
            }
            (_, Some(y)) => {
                if let Some(h) = table_header(y) {
                    table = Some(h);
                }
                // A dropped line and the next taken one: one line changed.
                let old = if dropped.is_empty() {
                    String::new()
                } else {
                    dropped.remove(0).to_string()
                };
                out.push(DiffLine {
                    line: j + 1,
                    table: table.clone(),
                    old,
                    new: y.to_string(),
                });
                j += 1;
            }
            (None, None) => break,
        }
    }
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_added_line_shows_alone_and_a_changed_one_against_its_old_text() {
        let old = "[joints.base]\noffset_deg = 0.0\nmin_deg = -80.0\n";
        let new = "[joints.base]\noffset_deg = 4.03\ngain = 1.0100\nmin_deg = -80.0\n";
        let d = inserted_diff(old, new);
        assert_eq!(d.len(), 2, "{d:?}");
        assert_eq!(
            (d[0].line, d[0].old.as_str(), d[0].new.as_str()),
            (2, "offset_deg = 0.0", "offset_deg = 4.03")
        );
        assert_eq!(
            (d[1].line, d[1].old.as_str(), d[1].new.as_str()),
            (3, "", "gain = 1.0100")
        );
        assert_eq!(d[1].table.as_deref(), Some("[joints.base]"));
    }
}
