//! Registration on real photographs nobody on this project made: OpenCV's own chessboard
//! views (`../shared/data/opencv-left`, 9 x 6 inner corners, a board of 10 x 7 squares).
//! The camera is calibrated from the same photos with `visarm calibrate --write`; then
//! `visarm register --image` must find the board where OpenCV's own `solvePnP` puts it, with
//! the printed squares' shades where the pose says they are, or refuse with a reason.

use assert_cmd::Command;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use opencv::core::{Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

const PHOTOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/opencv-left");
/// The printed squares' side in our config; the photos' true size is unknown, and only the
/// distances scale with it, mm.
const SQUARE_MM: f64 = 25.0;

fn visarm() -> Command {
    Command::cargo_bin("visarm").unwrap()
}

fn photos() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(PHOTOS)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "jpg"))
        .collect();
    v.sort();
    v
}

/// The shipped config with OpenCV's board and the photos' intrinsics, as a file in `dir`.
fn photo_config(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string("config/visarm.toml").unwrap();
    // OpenCV's board has 10 squares along x, as ours: only y and the square change.
    let text = text
        .replace("squares_y = 6\n", "squares_y = 7\n")
        .replace("square_mm = 23.0\n", &format!("square_mm = {SQUARE_MM}\n"))
        // The markers' strips move out with the larger board (they are not used here).
        .replace("-30.5] }", "-38.0] }")
        .replace("122.5] }", "164.0] }");
    let path = dir.join("photos.toml");
    std::fs::write(&path, text).unwrap();
    let out = visarm()
        .arg("--config")
        .arg(&path)
        .args(["calibrate", "--pattern", "9x6", "--square-mm"])
        .arg(SQUARE_MM.to_string())
        .arg("--images")
        .arg(PHOTOS)
        .arg("--write")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "calibrate: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    path
}

/// OpenCV's own answer: `findChessboardCorners` with its default flags, `cornerSubPix`, and
/// `solvePnP` with the calibrated intrinsics. The camera's distance from the inner corners'
/// centre, mm (the same whichever way OpenCV ordered the corners); `None` when OpenCV does not
/// find the board.
fn opencv_camera_distance(config: &visarm::config::Config, photo: &Path) -> Option<f64> {
    let gray =
        opencv::imgcodecs::imread(photo.to_str().unwrap(), opencv::imgcodecs::IMREAD_GRAYSCALE)
            .unwrap();
    let mut corners = Vector::<Point2f>::new();
    let flags =
        opencv::calib3d::CALIB_CB_ADAPTIVE_THRESH | opencv::calib3d::CALIB_CB_NORMALIZE_IMAGE;
    if !opencv::calib3d::find_chessboard_corners(&gray, Size::new(9, 6), &mut corners, flags)
        .unwrap()
    {
        return None;
    }
    opencv::imgproc::corner_sub_pix(
        &gray,
        &mut corners,
        Size::new(5, 5),
        Size::new(-1, -1),
        TermCriteria::new(
            opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
            40,
            1e-3,
        )
        .unwrap(),
    )
    .unwrap();
    let object: Vector<Point3f> = (0..6)
        .flat_map(|j| (0..9).map(move |i| (i, j)))
        .map(|(i, j)| {
            Point3f::new(
                i as f32 * SQUARE_MM as f32,
                j as f32 * SQUARE_MM as f32,
                0.0,
            )
        })
        .collect();
    let c = &config.camera;
    let k = Mat::from_slice_2d(&[
        [c.fx_px, 0.0, c.cx_px],
        [0.0, c.fy_px, c.cy_px],
        [0.0, 0.0, 1.0],
    ])
    .unwrap();
    let dist = Mat::from_slice(&c.distortion).unwrap();
    let (mut rvec, mut tvec) = (Mat::default(), Mat::default());
    assert!(
        opencv::calib3d::solve_pnp(
            &object,
            &corners,
            &k,
            &dist,
            &mut rvec,
            &mut tvec,
            false,
            opencv::calib3d::SOLVEPNP_ITERATIVE,
        )
        .unwrap()
    );
    let r: Vec<f64> = (0..3).map(|i| *rvec.at::<f64>(i).unwrap()).collect();
    let t: Vec<f64> = (0..3).map(|i| *tvec.at::<f64>(i).unwrap()).collect();
    let pose = Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(r[0], r[1], r[2])),
    );
    let centre = Point3::new(4.0 * SQUARE_MM, 2.5 * SQUARE_MM, 0.0);
    Some((pose * centre).coords.norm())
}

fn register(config: &Path, photo: &Path) -> (i32, Value) {
    let out = visarm()
        .arg("--config")
        .arg(config)
        .args(["register", "--json", "--image"])
        .arg(photo)
        .output()
        .unwrap();
    let json = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON ({e}): {}", String::from_utf8_lossy(&out.stderr)));
    (out.status.code().unwrap(), json)
}

#[test]
fn opencv_s_photos_are_registered_where_opencv_puts_the_camera_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let config_path = photo_config(dir.path());
    let config = visarm::config::Config::load(&config_path).unwrap();
    assert_eq!(
        (config.camera.width_px, config.camera.height_px),
        (640, 480)
    );
    let centre = Point3::new(4.0 * SQUARE_MM, 2.5 * SQUARE_MM, 0.0);
    let (mut registered, mut lines, mut wrong) = (0, Vec::new(), Vec::new());
    for photo in photos() {
        let name = photo.file_name().unwrap().to_string_lossy().to_string();
        let reference = opencv_camera_distance(&config, &photo);
        let (code, report) = register(&config_path, &photo);
        if code != 0 {
            assert_eq!(code, 6, "{name}: {report}");
            assert_eq!(report["found"], false, "{name}: {report}");
            let reason = report["reason"].as_str().unwrap_or_default().to_string();
            assert!(!reason.is_empty(), "{name}: a refusal says why");
            lines.push(format!("{name}: refused: {reason}"));
            continue;
        }
        registered += 1;
        let cam: Vec<f64> = serde_json::from_value(report["camera_in_board_mm"].clone()).unwrap();
        let cam = Point3::new(cam[0], cam[1], cam[2]);
        // The camera looks at the printed side: the board frame's z points away from it.
        if cam.z >= 0.0 {
            wrong.push(format!("{name}: camera behind the board at {cam}"));
        }
        if let Some(why) = shades_disagree(&photo, &report) {
            wrong.push(format!("{name}: {why}"));
        }
        let ours = (cam - centre).norm();
        match reference {
            Some(want) if (ours - want).abs() <= 0.2 => {}
            Some(want) => wrong.push(format!(
                "{name}: camera {ours:.2} mm from the board centre, OpenCV says {want:.2}"
            )),
            None => wrong.push(format!("{name}: registered where OpenCV finds no board")),
        }
        lines.push(format!(
            "{name}: {} corners, RMS {:.3} px, camera {ours:.2} mm (OpenCV {:.2})",
            report["corners_used"],
            report["reprojection_rms_px"].as_f64().unwrap_or(f64::NAN),
            reference.unwrap_or(f64::NAN)
        ));
    }
    eprintln!("{}", lines.join("\n"));
    assert!(wrong.is_empty(), "confidently wrong:\n{}", wrong.join("\n"));
    assert!(
        registered >= 12,
        "{registered} of 13 registered:\n{}",
        lines.join("\n")
    );
}

/// Whether the squares' shades contradict the pose: square (0, 0) must be dark and its
/// neighbours along x and y light (a pose turned by 180 deg has them the other way round on
/// this board). The squares' centres are found from the reported outline (the squares plus
/// `vision.board_margin_mm`) by the plane's homography.
fn shades_disagree(photo: &Path, report: &Value) -> Option<String> {
    let margin = 12.0;
    let outline: Vec<[f64; 2]> = serde_json::from_value(report["board_outline_px"].clone()).ok()?;
    let (x0, x1) = (-SQUARE_MM - margin, 9.0 * SQUARE_MM + margin);
    let (y0, y1) = (-SQUARE_MM - margin, 6.0 * SQUARE_MM + margin);
    let board: Vector<Point2f> = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        .iter()
        .map(|&(x, y)| Point2f::new(x as f32, y as f32))
        .collect();
    let image: Vector<Point2f> = outline
        .iter()
        .map(|p| Point2f::new(p[0] as f32, p[1] as f32))
        .collect();
    let h = opencv::imgproc::get_perspective_transform(&board, &image, opencv::core::DECOMP_LU)
        .unwrap();
    let gray =
        opencv::imgcodecs::imread(photo.to_str().unwrap(), opencv::imgcodecs::IMREAD_GRAYSCALE)
            .unwrap();
    let grey_at = |x: f64, y: f64| -> f64 {
        let src: Vector<Point2f> = [Point2f::new(x as f32, y as f32)].into_iter().collect();
        let mut dst = Vector::<Point2f>::new();
        opencv::core::perspective_transform(&src, &mut dst, &h).unwrap();
        let p = dst.get(0).unwrap();
        let (u, v) = (p.x.round() as i32, p.y.round() as i32);
        let mut sum = 0.0;
        for dv in -1..=1 {
            for du in -1..=1 {
                sum += f64::from(*gray.at_2d::<u8>(v + dv, u + du).unwrap());
            }
        }
        sum / 9.0
    };
    let half = SQUARE_MM / 2.0;
    let dark = grey_at(-half, -half);
    let along_x = grey_at(half, -half);
    let along_y = grey_at(-half, half);
    (dark + 40.0 > along_x.min(along_y)).then(|| {
        format!(
            "square (0, 0) is not dark beside its neighbours: grey {dark:.0} against {along_x:.0} \
             and {along_y:.0}"
        )
    })
}

#[test]
fn the_pipelines_grey_of_every_photo_is_opencvs() {
    for photo in photos() {
        let bgr =
            opencv::imgcodecs::imread(photo.to_str().unwrap(), opencv::imgcodecs::IMREAD_COLOR)
                .unwrap();
        let mut theirs = Mat::default();
        opencv::imgproc::cvt_color_def(&bgr, &mut theirs, opencv::imgproc::COLOR_BGR2GRAY).unwrap();
        let mut ours = Mat::default();
        visarm::vision::gray::gray_into(
            bgr.data_bytes().unwrap(),
            bgr.cols(),
            bgr.rows(),
            &mut ours,
        )
        .unwrap();
        assert_eq!(
            ours.data_bytes().unwrap(),
            theirs.data_bytes().unwrap(),
            "{}",
            photo.display()
        );
    }
}
