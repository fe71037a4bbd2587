//! Maps a key path such as `joints.base.min_deg` or `dh[1].a_mm` to a line and column of the
//! source, so that every config error can point at the offending text.

use toml_edit::{Document, Item};

/// A 1-based position in the source text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Position {
    pub line: usize,
    pub column: usize,
}

/// Converts a byte offset into a 1-based line and column (columns count characters).
pub fn position_of(source: &str, offset: usize) -> Position {
    let offset = offset.min(source.len());
    let before = &source[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    Position { line, column }
}

/// The position of the deepest part of `path` that exists in the document: the value itself when
/// present, else its key, else the nearest enclosing table that exists.
pub fn locate(source: &str, path: &str) -> Option<Position> {
    let doc = Document::parse(source).ok()?;
    let mut item: &Item = doc.as_item();
    let mut best = None;
    for segment in segments(path) {
        let next = match segment {
            Segment::Key(key) => {
                let table = item.as_table_like()?;
                let (k, v) = match table.get_key_value(key) {
                    Some(kv) => kv,
                    None => break,
                };
                best = k.span().or(best);
                v
            }
            Segment::Index(index) => match item.get(index) {
                Some(v) => v,
                None => break,
            },
        };
        best = next.span().or(best);
        item = next;
    }
    best.map(|span| position_of(source, span.start))
}

pub(super) enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

pub(super) fn segments(path: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, rest) = part.split_once('[').unwrap_or((part, ""));
        if !key.is_empty() {
            out.push(Segment::Key(key));
        }
        for index in rest.split('[') {
            if let Ok(i) = index.trim_end_matches(']').parse() {
                out.push(Segment::Index(i));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str =
        "backend = \"sim\"\n[joints.base]\nmin_deg = -80.0\n\n[[dh]]\na_mm = 1\n[[dh]]\na_mm = 2\n";

    #[test]
    fn finds_nested_keys_and_array_items() {
        assert_eq!(
            locate(SRC, "backend"),
            Some(Position {
                line: 1,
                column: 11
            })
        );
        assert_eq!(
            locate(SRC, "joints.base.min_deg"),
            Some(Position {
                line: 3,
                column: 11
            })
        );
        assert_eq!(
            locate(SRC, "dh[1].a_mm"),
            Some(Position { line: 8, column: 8 })
        );
    }

    #[test]
    fn missing_key_falls_back_to_its_table() {
        assert_eq!(locate(SRC, "joints.base.max_deg").map(|p| p.line), Some(2));
    }
}
