//! Saving into the config (the console's offsets, `calibrate --write`) writes the file the user
//! means: through a symbolic link to its target (the link kept), in place for a hard-linked
//! file (every name keeps showing it), never over a `.bak` that is not a regular file, and
//! never into a read-only file.

use std::os::unix::fs::{MetadataExt, PermissionsExt, symlink};
use std::path::{Path, PathBuf};
use std::process::Command;
use visarm::config::edit::{EditError, backup_path, save_offsets};
use visarm::config::{Config, FileKind};
use visarm::joint::Joint;

fn shipped() -> String {
    std::fs::read_to_string("config/visarm.toml").unwrap()
}

fn rig_file(dir: &Path) -> PathBuf {
    let file = dir.join("rig.toml");
    std::fs::write(&file, shipped()).unwrap();
    file
}

fn base_offset(file: &Path) -> f64 {
    Config::load(file).unwrap().joints.base.offset_deg
}

#[test]
fn a_symlinked_config_is_written_through_to_its_target_and_stays_a_link() {
    let tmp = tempfile::tempdir().unwrap();
    let target = rig_file(tmp.path());
    let link_dir = tmp.path().join("checkout/config");
    std::fs::create_dir_all(&link_dir).unwrap();
    let link = link_dir.join("visarm.toml");
    symlink("../../rig.toml", &link).unwrap();
    let backup = save_offsets(&link, &[(Joint::Base, 4.0)]).unwrap();
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(base_offset(&target), 4.0);
    assert_eq!(base_offset(&link), 4.0);
    assert_eq!(backup, backup_path(&target.canonicalize().unwrap()));
    assert_eq!(std::fs::read_to_string(&backup).unwrap(), shipped());
    assert!(!backup_path(&link).exists());
}

#[test]
fn a_symlinked_bak_is_refused_and_its_target_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    let victim = tmp.path().join("victim.txt");
    std::fs::write(&victim, "keep").unwrap();
    symlink(&victim, backup_path(&file)).unwrap();
    let err = save_offsets(&file, &[(Joint::Base, 4.0)]).unwrap_err();
    assert!(
        matches!(
            &err,
            EditError::BackupNotRegular {
                kind: FileKind::Symlink,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("rig.toml.bak: a symbolic link"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), shipped());
}

#[test]
fn a_bak_that_is_a_folder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    std::fs::create_dir(backup_path(&file)).unwrap();
    let err = save_offsets(&file, &[(Joint::Base, 4.0)]).unwrap_err();
    assert!(
        matches!(
            &err,
            EditError::BackupNotRegular {
                kind: FileKind::Directory,
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), shipped());
}

#[test]
fn a_bak_that_is_a_fifo_is_refused_without_blocking() {
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    let made = Command::new("mkfifo")
        .arg(backup_path(&file))
        .status()
        .unwrap();
    assert!(made.success());
    let err = save_offsets(&file, &[(Joint::Base, 4.0)]).unwrap_err();
    assert!(
        matches!(
            &err,
            EditError::BackupNotRegular {
                kind: FileKind::Fifo,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn a_hard_linked_bak_is_replaced_without_touching_its_other_name() {
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    let other = tmp.path().join("other.txt");
    std::fs::write(&other, "keep").unwrap();
    std::fs::hard_link(&other, backup_path(&file)).unwrap();
    save_offsets(&file, &[(Joint::Base, 4.0)]).unwrap();
    assert_eq!(std::fs::read_to_string(&other).unwrap(), "keep");
    assert_eq!(
        std::fs::read_to_string(backup_path(&file)).unwrap(),
        shipped()
    );
}

#[test]
fn a_hard_linked_config_is_rewritten_in_place_so_every_name_sees_the_save() {
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    let second = tmp.path().join("second-name.toml");
    std::fs::hard_link(&file, &second).unwrap();
    let inode = std::fs::metadata(&file).unwrap().ino();
    let backup = save_offsets(&file, &[(Joint::Base, 4.0)]).unwrap();
    assert_eq!(std::fs::metadata(&file).unwrap().ino(), inode);
    assert_eq!(std::fs::metadata(&file).unwrap().nlink(), 2);
    assert_eq!(base_offset(&second), 4.0);
    assert_eq!(std::fs::read_to_string(backup).unwrap(), shipped());
    // A shorter text leaves no tail of the longer one behind.
    save_offsets(&file, &[(Joint::Base, 0.0)]).unwrap();
    let text = std::fs::read_to_string(&second).unwrap();
    assert!(
        text.ends_with('\n') && Config::load(&second).is_ok(),
        "{text}"
    );
}

#[test]
fn a_read_only_config_is_refused_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).unwrap();
    let err = save_offsets(&file, &[(Joint::Base, 4.0)]).unwrap_err();
    assert!(
        matches!(&err, EditError::ReadOnly { mode: 0o444, .. }),
        "{err:?}"
    );
    let text = err.to_string();
    assert!(text.contains("rig.toml: read-only (mode 0444)"), "{text}");
    assert_eq!(text.lines().count(), 1, "{text}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), shipped());
    assert_eq!(
        std::fs::metadata(&file).unwrap().permissions().mode() & 0o777,
        0o444
    );
    assert!(!backup_path(&file).exists());
}

#[test]
fn the_saved_file_keeps_its_mode() {
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o640)).unwrap();
    save_offsets(&file, &[(Joint::Base, 4.0)]).unwrap();
    let mode = std::fs::metadata(&file).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
}

#[test]
fn a_config_link_that_loops_is_refused_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a.toml");
    let b = tmp.path().join("b.toml");
    symlink(&b, &a).unwrap();
    symlink(&a, &b).unwrap();
    let err = save_offsets(&a, &[(Joint::Base, 4.0)]).unwrap_err();
    assert!(matches!(err, EditError::Unreadable(_)), "{err:?}");
    assert!(err.to_string().contains("a.toml"), "{err}");
}

#[test]
fn calibrate_arm_refuses_a_read_only_config_as_bad_input() {
    // It said so with exit 5, a fault, where `calibrate --write` says exit 2.
    let tmp = tempfile::tempdir().unwrap();
    let file = rig_file(tmp.path());
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_visarm"))
        .arg("--config")
        .arg(&file)
        .args(["calibrate-arm", "--write", "--sim-bias", "base=2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("rig.toml: read-only (mode 0444)"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), shipped());
    assert!(!backup_path(&file).exists());
}
