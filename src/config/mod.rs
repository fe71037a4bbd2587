//! The rig description: loading with located errors, validation and comment-preserving edits.

mod calibration;
mod check;
pub mod console;
pub mod edit;
mod edit_error;
mod firmware;
mod grasp;
mod locate;
mod pick;
mod schema;
mod servo;
mod validate;
mod vision;
mod workspace;

mod error;
mod find;
mod read;
mod save;

pub use calibration::{ArmCalibration, JawTarget, NoiseModel, SteerPrior, Tolerance};
pub use check::Problem;
pub use error::{ConfigError, ConfigIssue, FileKind};
pub use find::{LOCAL_PATH, SearchEnv, candidates, find, find_with};
pub use firmware::{Firmware, Protocol, SimFirmware};
pub use grasp::GraspCheck;
pub use locate::{Position, locate, path_at, position_of};
pub use pick::Pick;
pub use read::{MAX_FILE_BYTES, read_source};
pub use schema::*;
pub use servo::VisualServo;
pub use validate::{
    MAX_IMAGE_PX, SIM_ANGLE_ERROR_DEG, SIM_BIAS_LIMIT_DEG, SIM_DH_LENGTH_ERROR_MM, SIM_GAIN_RANGE,
    SIM_LIGHT_LEVEL_RANGE, SIM_MAX_CUBES, SIM_MOUNT_ERROR_MM, validate,
};
pub use vision::{Calibration, PositionMethod, Registration, Vision};
pub use workspace::{Aruco, MarkerDictionary, MarkerPlace, RegistrationMethod, Workspace};

use std::path::Path;

/// The shipped `config/visarm.toml`, for unit tests.
#[cfg(test)]
pub(crate) fn shipped() -> Config {
    Config::parse(
        include_str!("../../config/visarm.toml"),
        Path::new("config/visarm.toml"),
    )
    .expect("the shipped config is valid")
}

impl Config {
    /// Reads, parses and validates a config file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        Config::parse(&read_source(path)?, path)
    }

    /// Parses and validates config text; `file` only names it in errors.
    pub fn parse(source: &str, file: &Path) -> Result<Config, ConfigError> {
        let invalid = |issues| ConfigError::Invalid { issues };
        let config: Config = toml::from_str(source).map_err(|e| {
            let start = e.span().map(|s| s.start);
            // The parser echoes a float where an integer belongs as 309 digits for 1e308.
            let message = crate::number_text::short_numbers(e.message().trim());
            let (key, message) = match e.span() {
                Some(span) if message == "duplicate key" => {
                    let key = duplicate_key_path(source, span);
                    let name = key.rsplit('.').next().unwrap_or_default().to_string();
                    (
                        key,
                        format!("duplicate key `{name}`: it is already set above"),
                    )
                }
                Some(span) => (path_at(source, span.start), message),
                None => (String::new(), message),
            };
            invalid(vec![ConfigIssue {
                file: file.to_path_buf(),
                position: start.map(|s| position_of(source, s)),
                key,
                message,
            }])
        })?;
        let problems = validate(&config);
        if problems.is_empty() {
            return Ok(config);
        }
        Err(invalid(
            problems
                .into_iter()
                .map(|p| ConfigIssue {
                    file: file.to_path_buf(),
                    position: locate(source, &p.path),
                    key: p.path,
                    // A bound derived from a huge value (a pose's range from a limit of
                    // 1e-300) is said short too.
                    message: crate::number_text::short_numbers(&p.message),
                })
                .collect(),
        ))
    }
}

/// The dotted path of a duplicated key whose second occurrence spans `span`: the nearest table
/// header above it and the key itself (the document does not parse, so it is read as text).
fn duplicate_key_path(source: &str, span: std::ops::Range<usize>) -> String {
    let key = source.get(span.clone()).unwrap_or_default().trim();
    let before = source.get(..span.start).unwrap_or_default();
    let header = before
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| {
            let l = l.split('#').next().unwrap_or_default().trim();
            l.trim_start_matches('[')
                .trim_end_matches(']')
                .trim()
                .to_string()
        });
    match header {
        Some(h) if !h.is_empty() => format!("{h}.{key}"),
        _ => key.to_string(),
    }
}
