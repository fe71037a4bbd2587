//! Where the config file is: `--config`, else `$VISARM_CONFIG`, else `./config/visarm.toml`,
//! else `$XDG_CONFIG_HOME/visarm/visarm.toml` (`~/.config` when unset). A path given explicitly
//! (flag or variable) is the only one tried, so a typo in it is an error rather than a silent
//! fall-back to another rig's file.

use super::error::ConfigError;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Relative to the working directory: a checkout's own config.
pub const LOCAL_PATH: &str = "config/visarm.toml";

/// The environment the search reads, passed in so that it can be tested.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SearchEnv {
    pub visarm_config: Option<OsString>,
    pub xdg_config_home: Option<OsString>,
    pub home: Option<OsString>,
}

impl SearchEnv {
    pub fn from_process() -> SearchEnv {
        SearchEnv {
            visarm_config: std::env::var_os("VISARM_CONFIG"),
            xdg_config_home: std::env::var_os("XDG_CONFIG_HOME"),
            home: std::env::var_os("HOME"),
        }
    }
}

/// Empty variables count as unset (as the XDG spec says for its own).
fn set(value: &Option<OsString>) -> Option<PathBuf> {
    value.as_ref().filter(|v| !v.is_empty()).map(PathBuf::from)
}

/// The paths to try, in order.
pub fn candidates(explicit: Option<&Path>, env: &SearchEnv) -> Vec<PathBuf> {
    if let Some(path) = explicit {
        return vec![path.to_path_buf()];
    }
    if let Some(path) = set(&env.visarm_config) {
        return vec![path];
    }
    let mut out = vec![PathBuf::from(LOCAL_PATH)];
    // The XDG spec ignores a relative $XDG_CONFIG_HOME.
    let config_home = set(&env.xdg_config_home)
        .filter(|p| p.is_absolute())
        .or_else(|| set(&env.home).map(|h| h.join(".config")));
    if let Some(dir) = config_home {
        out.push(dir.join("visarm").join("visarm.toml"));
    }
    out
}

/// The first candidate that exists (as anything: reading it decides whether it is usable).
pub fn find_with(explicit: Option<&Path>, env: &SearchEnv) -> Result<PathBuf, ConfigError> {
    let tried = candidates(explicit, env);
    match tried.iter().find(|p| std::fs::symlink_metadata(p).is_ok()) {
        Some(found) => Ok(found.clone()),
        None => Err(ConfigError::NotFound { tried }),
    }
}

/// [`find_with`] the process environment.
pub fn find(explicit: Option<&Path>) -> Result<PathBuf, ConfigError> {
    find_with(explicit, &SearchEnv::from_process())
}
