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

/// The key path (`joints.elbow.offset_deg`, `dh[1].a_mm`) of the deepest key or value whose
/// text contains byte `offset`; empty when it lies outside every key.
pub fn path_at(source: &str, offset: usize) -> String {
    let Ok(doc) = Document::parse(source) else {
        return String::new();
    };
    let mut best = Vec::new();
    let mut path = Vec::new();
    walk(doc.as_item(), offset, &mut path, &mut best);
    best.join(".").replace(".[", "[")
}

fn contains(span: Option<std::ops::Range<usize>>, offset: usize) -> bool {
    span.is_some_and(|s| s.start <= offset && offset < s.end.max(s.start + 1))
}

fn walk(item: &Item, offset: usize, path: &mut Vec<String>, best: &mut Vec<String>) {
    let mut visit = |part: String, child: &Item, hit: bool, path: &mut Vec<String>| {
        path.push(part);
        if (hit || contains(child.span(), offset)) && path.len() > best.len() {
            *best = path.clone();
        }
        walk(child, offset, path, best);
        path.pop();
    };
    if let Some(table) = item.as_table_like() {
        for (key, child) in table.iter() {
            let hit = table
                .get_key_value(key)
                .is_some_and(|(k, _)| contains(k.span(), offset));
            visit(key.to_string(), child, hit, path);
        }
    } else if let Some(array) = item.as_array_of_tables() {
        for (i, t) in array.iter().enumerate() {
            let child = Item::Table(t.clone());
            visit(format!("[{i}]"), &child, false, path);
        }
    } else if let Some(array) = item.as_array() {
        for (i, v) in array.iter().enumerate() {
            let child = Item::Value(v.clone());
            visit(format!("[{i}]"), &child, false, path);
        }
    }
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
    fn path_at_names_the_key_under_an_offset() {
        let offset = SRC.find("-80.0").unwrap();
        assert_eq!(path_at(SRC, offset), "joints.base.min_deg");
        let offset = SRC.rfind("a_mm").unwrap();
        assert_eq!(path_at(SRC, offset), "dh[1].a_mm");
    }

    #[test]
    fn missing_key_falls_back_to_its_table() {
        assert_eq!(locate(SRC, "joints.base.max_deg").map(|p| p.line), Some(2));
    }
}
