//! Fixtures made once per build of the binary and shared by the tests of a run: nextest runs
//! each test in its own process, so a `OnceLock` would make them again in every test.

use super::BIN;
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

/// The directory `name` under the target's tmp dir, filled by `make` the first time a test of
/// this build of `visarm` asks for it. `make` fills a fresh directory that is then renamed into
/// place, so no test sees a half-made one; when two tests make it at once, the first rename
/// wins and the other's copy is dropped. Earlier builds' copies are removed. Callers treat it
/// as read-only (a test that edits works on a copy).
pub fn made_once(name: &str, make: impl FnOnce(&Path)) -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let built = std::fs::metadata(BIN)
        .and_then(|m| m.modified())
        .expect("the visarm binary's time")
        .duration_since(UNIX_EPOCH)
        .expect("after 1970")
        .as_nanos();
    let dir = tmp.join(format!("{name}-{built}"));
    if dir.is_dir() {
        return dir;
    }
    std::fs::create_dir_all(tmp).expect("the target's tmp dir");
    let fresh = tempfile::tempdir_in(tmp).expect("a fresh dir");
    make(fresh.path());
    let fresh = fresh.keep();
    if std::fs::rename(&fresh, &dir).is_err() {
        assert!(dir.is_dir(), "cannot put {} in place", dir.display());
        let _ = std::fs::remove_dir_all(&fresh);
    }
    for old in std::fs::read_dir(tmp)
        .expect("the target's tmp dir")
        .flatten()
    {
        let path = old.path();
        let stale = path.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
            n.strip_prefix(name)
                .and_then(|rest| rest.strip_prefix('-'))
                .is_some_and(|stamp| stamp != built.to_string() && stamp.parse::<u128>().is_ok())
        });
        if stale {
            let _ = std::fs::remove_dir_all(path);
        }
    }
    dir
}
