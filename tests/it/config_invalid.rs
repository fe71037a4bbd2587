//! Every refusal of a bad config, one small case file each under `tests/configs/invalid/`.
//!
//! A case file patches the shipped `config/visarm.toml` (`[set]` replaces or adds values,
//! `remove` deletes keys, `[insert]` adds a raw `text` line after the first line that starts
//! with `after`, for what a TOML editor cannot write, such as a duplicate key) and says which
//! key the error must name and what it must say. The test
//! writes the patched file, loads it, and checks the error names that file, the line where the
//! key stands (found independently in the patched text), the key and the message.

use std::path::{Path, PathBuf};
use toml_edit::{DocumentMut, Item};
use visarm::config::{Config, ConfigError};

const SHIPPED: &str = "config/visarm.toml";

enum Seg {
    Key(String),
    Index(usize),
}

fn segments(path: &str) -> Vec<Seg> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, rest) = part.split_once('[').unwrap_or((part, ""));
        out.push(Seg::Key(key.to_string()));
        for i in rest.split('[').filter(|s| !s.is_empty()) {
            out.push(Seg::Index(i.trim_end_matches(']').parse().unwrap()));
        }
    }
    out
}

fn slot<'a>(mut item: &'a mut Item, segs: &[Seg]) -> &'a mut Item {
    for seg in segs {
        item = match seg {
            Seg::Key(k) => &mut item[k.as_str()],
            Seg::Index(i) => &mut item[*i],
        };
    }
    item
}

/// The text with `insert.text` added after the first line starting with `insert.after`, and the
/// 1-based line it landed on.
fn inserted(text: &str, case: &DocumentMut) -> (String, Option<usize>) {
    let Some(insert) = case.get("insert") else {
        return (text.to_string(), None);
    };
    let after = insert["after"].as_str().unwrap();
    let line = insert["text"].as_str().unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with(after))
        .unwrap_or_else(|| panic!("no line starts with {after:?}"))
        + 1;
    lines.insert(at, line);
    (lines.join("\n") + "\n", Some(at + 1))
}

fn patched(case: &DocumentMut) -> String {
    let mut doc: DocumentMut = std::fs::read_to_string(SHIPPED).unwrap().parse().unwrap();
    if let Some(set) = case.get("set").and_then(Item::as_table) {
        for (path, value) in set.iter() {
            *slot(doc.as_item_mut(), &segments(path)) = value.clone();
        }
    }
    if let Some(remove) = case.get("remove").and_then(Item::as_array) {
        for path in remove.iter().filter_map(|v| v.as_str()) {
            let segs = segments(path);
            let (last, parent) = segs.split_last().unwrap();
            let Seg::Key(last) = last else {
                panic!("remove takes keys")
            };
            slot(doc.as_item_mut(), parent)
                .as_table_like_mut()
                .unwrap()
                .remove(last);
        }
    }
    doc.to_string()
}

/// The 1-based line of `key_path` in `text`, found by reading the text line by line: the
/// longest table-header prefix of the path, then the first line in that section that assigns
/// the next key (or the header itself when nothing follows).
fn line_of(text: &str, key_path: &str) -> usize {
    let lines: Vec<&str> = text.lines().collect();
    let keys: Vec<String> = segments(key_path)
        .into_iter()
        .map(|s| match s {
            Seg::Key(k) => k,
            Seg::Index(i) => format!("#{i}"),
        })
        .collect();
    for n in (0..=keys.len()).rev() {
        let header: Vec<&str> = keys[..n]
            .iter()
            .filter(|k| !k.starts_with('#'))
            .map(String::as_str)
            .collect();
        let index: usize = keys[..n]
            .last()
            .and_then(|k| k.strip_prefix('#'))
            .map_or(0, |i| i.parse().unwrap());
        let (plain, array) = (
            format!("[{}]", header.join(".")),
            format!("[[{}]]", header.join(".")),
        );
        let start = if n == 0 {
            Some(0)
        } else {
            lines
                .iter()
                .enumerate()
                .filter(|(_, l)| {
                    l.trim_start().starts_with(&plain) || l.trim_start().starts_with(&array)
                })
                .nth(index)
                .map(|(i, _)| i)
        };
        let Some(start) = start else { continue };
        let Some(next) = keys.get(n).filter(|k| !k.starts_with('#')) else {
            return start + 1;
        };
        let end = lines[start + 1..]
            .iter()
            .position(|l| l.starts_with('['))
            .map_or(lines.len(), |p| start + 1 + p);
        let range = if n == 0 {
            0..end.max(start)
        } else {
            start + 1..end
        };
        let found = lines[range.clone()].iter().position(|l| {
            let l = l.trim_start();
            l.strip_prefix(next.as_str())
                .is_some_and(|r| r.trim_start().starts_with('='))
        });
        if let Some(p) = found {
            return range.start + p + 1;
        }
    }
    panic!("{key_path} is not in the patched text")
}

fn cases() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("tests/configs/invalid")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

fn check(case_file: &Path, dir: &Path) -> Result<(), String> {
    let case: DocumentMut = std::fs::read_to_string(case_file).unwrap().parse().unwrap();
    let key = case["expect"]["key"].as_str().unwrap().to_string();
    let contains = case["expect"]["contains"].as_str().unwrap().to_string();
    let (text, inserted_line) = inserted(&patched(&case), &case);
    let file = dir.join(case_file.file_name().unwrap());
    std::fs::write(&file, &text).unwrap();
    let err: ConfigError = match Config::load(&file) {
        Ok(_) => return Err("the config was accepted".into()),
        Err(e) => e,
    };
    let issue = err
        .issues()
        .iter()
        .find(|i| i.key == key)
        .ok_or_else(|| format!("no issue names `{key}`: {err}"))?;
    if !issue.message.contains(&contains) {
        return Err(format!("message `{}` lacks `{contains}`", issue.message));
    }
    let expected_line = inserted_line.unwrap_or_else(|| line_of(&text, &key));
    let line = issue.position.map(|p| p.line);
    if line != Some(expected_line) {
        return Err(format!(
            "points at line {line:?}, the key stands on line {expected_line}: {err}"
        ));
    }
    let shown = err.to_string();
    let prefix = format!("{}:{expected_line}:", file.display());
    if !shown
        .lines()
        .any(|l| l.starts_with(&prefix) && l.contains(&key))
    {
        return Err(format!(
            "the message does not start with `{prefix}` and name `{key}`: {shown}"
        ));
    }
    Ok(())
}

#[test]
fn the_shipped_config_is_valid() {
    Config::load(Path::new(SHIPPED)).unwrap();
}

#[test]
fn every_invalid_case_is_refused_with_file_line_key_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let all = cases();
    assert!(all.len() >= 45, "the case files are missing: {}", all.len());
    let failures: Vec<String> = all
        .iter()
        .filter_map(|case| {
            check(case, dir.path())
                .err()
                .map(|e| format!("{}: {e}", case.display()))
        })
        .collect();
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn a_syntax_error_names_its_line() {
    let err = Config::load(Path::new("tests/configs/broken/syntax.toml")).unwrap_err();
    let issue = &err.issues()[0];
    assert_eq!(issue.position.map(|p| p.line), Some(5), "{err}");
    assert!(
        err.to_string()
            .starts_with("tests/configs/broken/syntax.toml:5:"),
        "{err}"
    );
}

#[test]
fn a_missing_file_keeps_its_io_error() {
    let err = Config::load(Path::new("tests/configs/no-such.toml")).unwrap_err();
    match err {
        ConfigError::Read { file, source } => {
            assert_eq!(file, Path::new("tests/configs/no-such.toml"));
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected a read error, got {other:?}"),
    }
}

/// Every float in the shipped config with its key path and a way to replace it.
fn float_paths(item: &Item, path: &str, out: &mut Vec<String>) {
    let join = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    match item {
        Item::Value(v) => value_paths(v, path, out),
        Item::Table(t) => t.iter().for_each(|(k, i)| float_paths(i, &join(k), out)),
        Item::ArrayOfTables(a) => a.iter().enumerate().for_each(|(n, t)| {
            t.iter()
                .for_each(|(k, i)| float_paths(i, &format!("{path}[{n}].{k}"), out))
        }),
        Item::None => {}
    }
}

fn value_paths(value: &toml_edit::Value, path: &str, out: &mut Vec<String>) {
    match value {
        toml_edit::Value::Float(_) => out.push(path.to_string()),
        toml_edit::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(n, v)| value_paths(v, &format!("{path}[{n}]"), out)),
        toml_edit::Value::InlineTable(t) => t
            .iter()
            .for_each(|(k, v)| value_paths(v, &format!("{path}.{k}"), out)),
        _ => {}
    }
}

fn set_value(doc: &mut DocumentMut, path: &str, new: f64) {
    let mut item = doc.as_item_mut();
    for seg in segments(path) {
        item = match seg {
            Seg::Key(k) => &mut item[k.as_str()],
            Seg::Index(i) => &mut item[i],
        };
    }
    *item = toml_edit::value(new);
}

#[test]
fn every_float_in_the_config_is_checked_finite() {
    let source = std::fs::read_to_string(SHIPPED).unwrap();
    let doc: DocumentMut = source.parse().unwrap();
    let mut paths = Vec::new();
    float_paths(doc.as_item(), "", &mut paths);
    assert!(paths.len() > 80, "{} floats found", paths.len());
    let unchecked: Vec<String> = paths
        .iter()
        .flat_map(|path| [f64::NAN, f64::INFINITY, f64::NEG_INFINITY].map(|v| (path, v)))
        .filter_map(|(path, v)| {
            let mut patched = doc.clone();
            set_value(&mut patched, path, v);
            let named = |key: &str| {
                path == key
                    || path
                        .strip_prefix(key)
                        .is_some_and(|rest| rest.starts_with(['[', '.']))
            };
            match Config::parse(&patched.to_string(), Path::new("x.toml")) {
                Ok(_) => Some(format!("{path} = {v} accepted")),
                Err(e) if e.issues().iter().any(|i| named(&i.key)) => None,
                Err(e) => Some(format!("{path} = {v}: refused without naming it: {e}")),
            }
        })
        .collect();
    assert!(unchecked.is_empty(), "\n{}", unchecked.join("\n"));
}
