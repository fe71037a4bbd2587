//! What the loader reads and where it looks: only regular files of a sane size, UTF-8 with the
//! bad line named, and the search order `--config`, `$VISARM_CONFIG`, `./config/visarm.toml`,
//! `$XDG_CONFIG_HOME/visarm/visarm.toml` (`~/.config` by default).

use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::Command;
use visarm::config::{
    Config, ConfigError, FileKind, LOCAL_PATH, MAX_FILE_BYTES, SearchEnv, candidates, find_with,
};

const SHIPPED: &str = "config/visarm.toml";

#[test]
fn a_fifo_is_refused_without_opening_it() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("visarm.toml");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    // Opening a FIFO with no writer blocks: returning at all shows it was never opened.
    let err = Config::load(&fifo).unwrap_err();
    assert!(
        matches!(
            err,
            ConfigError::NotRegular {
                kind: FileKind::Fifo,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn a_device_and_a_directory_are_refused() {
    let err = Config::load(Path::new("/dev/zero")).unwrap_err();
    assert!(
        matches!(
            err,
            ConfigError::NotRegular {
                kind: FileKind::CharDevice,
                ..
            }
        ),
        "{err:?}"
    );
    let err = Config::load(Path::new("tests/configs")).unwrap_err();
    assert!(
        matches!(
            err,
            ConfigError::NotRegular {
                kind: FileKind::Directory,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn a_file_larger_than_the_limit_is_refused_unread() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    // Sparse: its size says what it is without writing a megabyte.
    std::fs::File::create(&big)
        .unwrap()
        .set_len(MAX_FILE_BYTES + 1)
        .unwrap();
    let err = Config::load(&big).unwrap_err();
    assert!(
        matches!(err, ConfigError::TooLarge { limit_bytes, .. } if limit_bytes == MAX_FILE_BYTES),
        "{err:?}"
    );
}

#[test]
fn invalid_utf8_names_its_line_and_keeps_the_cause() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("latin1.toml");
    let mut bytes = std::fs::read(SHIPPED).unwrap();
    // A Latin-1 'é' in a comment on line 2.
    let at = bytes.iter().position(|b| *b == b'\n').unwrap() + 3;
    bytes.insert(at, 0xe9);
    std::fs::write(&file, bytes).unwrap();
    let err = Config::load(&file).unwrap_err();
    let ConfigError::NotUtf8 { position, .. } = &err else {
        panic!("expected NotUtf8, got {err:?}");
    };
    assert_eq!((position.line, position.column), (2, 3));
    assert!(err.source().is_some_and(|s| s.is::<std::str::Utf8Error>()));
    assert!(err.to_string().contains("latin1.toml:2:3:"), "{err}");
}

fn env(visarm: Option<&str>, xdg: Option<&str>, home: Option<&str>) -> SearchEnv {
    SearchEnv {
        visarm_config: visarm.map(Into::into),
        xdg_config_home: xdg.map(Into::into),
        home: home.map(Into::into),
    }
}

#[test]
fn the_search_order_is_flag_variable_local_then_xdg() {
    let all = env(Some("/v/rig.toml"), Some("/xdg"), Some("/home/op"));
    assert_eq!(
        candidates(Some(Path::new("/flag.toml")), &all),
        [PathBuf::from("/flag.toml")]
    );
    assert_eq!(candidates(None, &all), [PathBuf::from("/v/rig.toml")]);
    let no_var = env(Some(""), Some("/xdg"), Some("/home/op"));
    assert_eq!(
        candidates(None, &no_var),
        [
            PathBuf::from(LOCAL_PATH),
            PathBuf::from("/xdg/visarm/visarm.toml")
        ]
    );
    // Unset or relative XDG_CONFIG_HOME: ~/.config.
    for xdg in [None, Some("relative")] {
        assert_eq!(
            candidates(None, &env(None, xdg, Some("/home/op"))),
            [
                PathBuf::from(LOCAL_PATH),
                PathBuf::from("/home/op/.config/visarm/visarm.toml")
            ]
        );
    }
}

#[test]
fn find_takes_the_first_that_exists_and_lists_the_tried_ones_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let xdg = dir.path().join("xdg");
    let found = xdg.join("visarm").join("visarm.toml");
    let xdg_env = env(None, xdg.to_str(), None);
    // Run from a directory without config/: the XDG file is next.
    let tried = candidates(None, &xdg_env);
    assert_eq!(tried.len(), 2);
    std::fs::create_dir_all(found.parent().unwrap()).unwrap();
    std::fs::copy(SHIPPED, &found).unwrap();
    // The working directory is the repository root, whose config/visarm.toml comes first.
    assert_eq!(
        find_with(None, &xdg_env).unwrap(),
        PathBuf::from(LOCAL_PATH)
    );
    let missing = dir.path().join("nowhere.toml");
    let err = find_with(Some(&missing), &xdg_env).unwrap_err();
    assert!(
        matches!(&err, ConfigError::NotFound { tried } if tried == std::slice::from_ref(&missing)),
        "{err:?}"
    );
}

fn fk_in(dir: &Path, config_var: Option<&Path>, xdg: &Path) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_visarm"));
    cmd.current_dir(dir)
        .args(["fk", "--joints", "0,0,0,0"])
        .env_remove("VISARM_CONFIG")
        .env("XDG_CONFIG_HOME", xdg);
    if let Some(path) = config_var {
        cmd.env("VISARM_CONFIG", path);
    }
    cmd.output().unwrap()
}

#[test]
fn outside_the_checkout_the_variable_or_xdg_finds_the_config() {
    let cwd = tempfile::tempdir().unwrap();
    let xdg = tempfile::tempdir().unwrap();
    let shipped = std::fs::canonicalize(SHIPPED).unwrap();

    let none = fk_in(cwd.path(), None, xdg.path());
    assert_eq!(none.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&none.stderr);
    let xdg_file = xdg.path().join("visarm/visarm.toml");
    assert!(
        stderr.contains("no config file found; tried config/visarm.toml, ")
            && stderr.contains(&xdg_file.display().to_string()),
        "{stderr}"
    );

    let by_var = fk_in(cwd.path(), Some(&shipped), xdg.path());
    assert_eq!(by_var.status.code(), Some(0), "{by_var:?}");
    assert!(String::from_utf8_lossy(&by_var.stdout).contains("tool point"));

    std::fs::create_dir_all(xdg_file.parent().unwrap()).unwrap();
    std::fs::copy(&shipped, &xdg_file).unwrap();
    let by_xdg = fk_in(cwd.path(), None, xdg.path());
    assert_eq!(by_xdg.status.code(), Some(0), "{by_xdg:?}");
}
