//! `visarm sim render --out DIR` rewrites its two files by rename: a link planted at either
//! name is replaced, its target never written.

use super::hostile::visarm;
use std::ffi::OsStr;
use std::os::unix::fs::symlink;

#[test]
fn links_planted_at_the_outputs_are_replaced_not_followed() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("scene");
    std::fs::create_dir(&out).unwrap();
    let victim = tmp.path().join("victim.txt");
    std::fs::write(&victim, "keep").unwrap();
    symlink(&victim, out.join("frame.png")).unwrap();
    symlink(&victim, out.join("truth.json")).unwrap();
    let run = visarm(&[
        OsStr::new("sim"),
        OsStr::new("render"),
        OsStr::new("--cubes"),
        OsStr::new("1"),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    for name in ["frame.png", "truth.json"] {
        let meta = std::fs::symlink_metadata(out.join(name)).unwrap();
        assert!(meta.file_type().is_file(), "{name} is a regular file now");
    }
    let frame = visarm::camera::read_image(
        &out.join("frame.png"),
        visarm::camera::SizeRule::at_most_max(),
    )
    .unwrap();
    assert_eq!((frame.width_px, frame.height_px), (1280, 720));
}
