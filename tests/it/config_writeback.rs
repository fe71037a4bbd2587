//! Write-back keeps every comment and byte that it was not asked to change, validates before it
//! writes, and keeps a backup.

use std::path::PathBuf;
use visarm::config::edit::{Edit, EditError, apply, backup_path, save, save_offsets};
use visarm::config::{Config, ConfigError};
use visarm::joint::Joint;

fn shipped() -> String {
    std::fs::read_to_string("config/visarm.toml").unwrap()
}

fn copy_of_shipped() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("visarm.toml");
    std::fs::write(&file, shipped()).unwrap();
    (dir, file)
}

#[test]
fn an_unchanged_value_round_trips_byte_for_byte() {
    let source = shipped();
    let out = apply(
        &source,
        "x.toml".as_ref(),
        &[Edit::new("joints.base.offset_deg", 0.0, 1)],
    )
    .unwrap();
    assert_eq!(out, source);
}

#[test]
fn saving_offsets_changes_only_those_values_and_keeps_their_comments() {
    let (_dir, file) = copy_of_shipped();
    let before = shipped();
    let backup = save_offsets(&file, &[(Joint::Base, 6.0), (Joint::Shoulder, -2.25)]).unwrap();
    let after = std::fs::read_to_string(&file).unwrap();

    let (b, a): (Vec<&str>, Vec<&str>) = (before.lines().collect(), after.lines().collect());
    assert_eq!(b.len(), a.len());
    let changed: Vec<(&str, &str)> = b
        .iter()
        .zip(&a)
        .filter(|(x, y)| x != y)
        .map(|(x, y)| (*x, *y))
        .collect();
    assert_eq!(
        changed,
        vec![
            (
                "offset_deg = 0.0    # servo minus joint angle, deg",
                "offset_deg = 6.00    # servo minus joint angle, deg"
            ),
            ("offset_deg = 0.0", "offset_deg = -2.25"),
        ]
    );
    assert!(after.ends_with('\n') && before.ends_with('\n'));

    let config = Config::load(&file).unwrap();
    assert_eq!(config.joints.base.offset_deg, 6.0);
    assert_eq!(config.joints.shoulder.offset_deg, -2.25);
    assert_eq!(std::fs::read_to_string(backup).unwrap(), before);
}

#[test]
fn a_change_that_makes_the_config_invalid_writes_nothing() {
    let (_dir, file) = copy_of_shipped();
    let err = save_offsets(&file, &[(Joint::Elbow, 80.0)]).unwrap_err();
    let EditError::Invalid(cause) = &err else {
        panic!("expected Invalid, got {err:?}");
    };
    assert!(
        cause
            .issues()
            .iter()
            .any(|i| i.key == "joints.elbow.offset_deg"),
        "{err}"
    );
    // source() is the validation error itself.
    let source = std::error::Error::source(&err).and_then(|s| s.downcast_ref::<ConfigError>());
    assert!(
        matches!(source, Some(ConfigError::Invalid { .. })),
        "{err:?}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), shipped());
    assert!(!backup_path(&file).exists());
}

#[test]
fn nan_and_unknown_keys_are_refused() {
    let (_dir, file) = copy_of_shipped();
    let err = save(&file, &[Edit::new("joints.base.offset_deg", f64::NAN, 2)]).unwrap_err();
    assert!(matches!(err, EditError::NotANumber { .. }), "{err}");
    let err = save(&file, &[Edit::new("joints.knee.offset_deg", 1.0, 2)]).unwrap_err();
    assert!(
        matches!(&err, EditError::MissingKey { path, .. } if path == "joints.knee.offset_deg"),
        "{err:?}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), shipped());
}

#[test]
fn array_elements_can_be_edited_in_place() {
    let source = shipped();
    let out = apply(
        &source,
        "x.toml".as_ref(),
        &[Edit::new("camera.distortion[1]", -0.3, 4)],
    )
    .unwrap();
    assert!(
        out.contains("distortion = [0.1402, -0.3000, 0.0, 0.0, 0.0]  # OpenCV k1, k2, p1, p2, k3"),
        "{out}"
    );
    assert_eq!(out.replace("-0.3000", "-0.2897"), source);
}

#[test]
fn a_second_save_keeps_the_previous_file_as_backup() {
    let (_dir, file) = copy_of_shipped();
    save_offsets(&file, &[(Joint::Base, 1.0)]).unwrap();
    let first = std::fs::read_to_string(&file).unwrap();
    save_offsets(&file, &[(Joint::Base, 2.0)]).unwrap();
    assert_eq!(std::fs::read_to_string(backup_path(&file)).unwrap(), first);
}

#[test]
fn an_unreadable_file_keeps_its_io_error_as_the_source() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("visarm.toml");
    let err = save_offsets(&missing, &[(Joint::Base, 1.0)]).unwrap_err();
    let cause = std::error::Error::source(&err)
        .and_then(|s| s.downcast_ref::<ConfigError>())
        .expect("the cause is kept");
    let ConfigError::Read { source, .. } = cause else {
        panic!("expected a read error, got {cause:?}");
    };
    assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
    assert!(!backup_path(&missing).exists());
}

#[test]
fn a_syntax_error_keeps_the_toml_error() {
    let err = apply("a = ", "x.toml".as_ref(), &[]).unwrap_err();
    assert!(matches!(err, EditError::Syntax { .. }), "{err:?}");
    assert!(
        std::error::Error::source(&err).is_some_and(|s| s.is::<toml_edit::TomlError>()),
        "{err:?}"
    );
}
