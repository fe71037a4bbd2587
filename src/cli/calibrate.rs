//! `visarm calibrate --images DIR --pattern COLSxROWS --square-mm S`: camera intrinsics from
//! chessboard photos, optionally written into the config's [camera] section.

use super::write_out;
use crate::camera::image_file::{SizeRule, list_images, read_gray};
use crate::config::Config;
use crate::config::edit::{Edit, save};
use crate::exit::{CommandError, ExitCode};
use crate::number_text::number;
use crate::vision::calibrate::{CalibrationResult, Pattern, View, calibrate};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Inner corners per row or column: OpenCV's chessboard finder needs at least 3 (it asserts
/// on fewer); more than 100 is no printable board.
const PATTERN_CORNERS: std::ops::RangeInclusive<u32> = 3..=100;
/// Side of one square: from a hundredth of a millimetre to a metre, so that the corner
/// coordinates and their squares stay well inside what calibrateCamera computes with.
const SQUARE_MM: (f64, f64) = (0.01, 1000.0);

#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Folder of chessboard photos (every image file in it is used).
    #[arg(long, value_name = "DIR")]
    pub images: PathBuf,
    /// Inner corners per row and per column, e.g. 9x6.
    #[arg(long, value_name = "COLSxROWS")]
    pub pattern: String,
    /// Side of one square, mm (any unit: only the extrinsics scale with it).
    #[arg(long, value_name = "S")]
    pub square_mm: f64,
    #[arg(long)]
    pub json: bool,
    /// Store the result in the config's [camera] section (comments kept, .bak written).
    #[arg(long)]
    pub write: bool,
}

pub fn run(
    config: &Config,
    config_path: &Path,
    args: &CalibrateArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let pattern = parse_pattern(&args.pattern, args.square_mm)?;
    let views = read_views(&args.images)?;
    let result = calibrate(&views, pattern, &config.vision.calibration)
        .map_err(|e| CommandError::bad_input(format!("{}: {e}", args.images.display())))?;
    let mut text = if args.json {
        let json = serde_json::json!({
            "rms_px": result.rms_px,
            "camera_matrix": result.camera_matrix,
            "dist_coeffs": result.dist_coeffs,
            "image_size": result.image_size,
            "views_used": result.views_used,
            "views_rejected": result.views_rejected,
            "per_view": result.per_view,
        });
        format!("{json}\n")
    } else {
        report(&result)
    };
    if args.write {
        let backup = save(config_path, &camera_edits(&result))
            .map_err(|e| CommandError::bad_input(e.to_string()))?;
        if !args.json {
            text.push_str(&format!(
                "wrote [camera] of {} (previous file kept as {})\n",
                config_path.display(),
                backup.display()
            ));
        }
    }
    write_out(out, &text)?;
    Ok(ExitCode::Ok)
}

/// `9x6` and a square size within [`SQUARE_MM`].
fn parse_pattern(text: &str, square_mm: f64) -> Result<Pattern, CommandError> {
    let (lo, hi) = (PATTERN_CORNERS.start(), PATTERN_CORNERS.end());
    let bad = || {
        CommandError::bad_input(format!(
            "--pattern {text}: expected inner corners as COLSxROWS, e.g. 9x6 (each {lo}..{hi})"
        ))
    };
    let (c, r) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let cols: u32 = c.trim().parse().map_err(|_| bad())?;
    let rows: u32 = r.trim().parse().map_err(|_| bad())?;
    if !PATTERN_CORNERS.contains(&cols) || !PATTERN_CORNERS.contains(&rows) {
        return Err(bad());
    }
    let (lo, hi) = SQUARE_MM;
    if !(square_mm.is_finite() && (lo..=hi).contains(&square_mm)) {
        return Err(CommandError::bad_input(format!(
            "--square-mm {}: outside the allowed range {lo}..{hi} (the side of one square, mm)",
            number(square_mm)
        )));
    }
    Ok(Pattern {
        cols,
        rows,
        square_mm,
    })
}

/// Every image file of `dir`, sorted by name, as grey images of at most the largest frame
/// the config allows (checked on each header before it is decoded).
fn read_views(dir: &Path) -> Result<Vec<View>, CommandError> {
    let files =
        list_images(dir).map_err(|e| CommandError::bad_input(e.to_string()).with_source(e))?;
    let mut views = Vec::new();
    for f in files {
        let gray = read_gray(&f, SizeRule::at_most_max())
            .map_err(|e| CommandError::bad_input(e.to_string()).with_source(e))?;
        let name = f.file_name().map_or_else(
            || f.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        views.push(View { name, gray });
    }
    Ok(views)
}

fn report(r: &CalibrationResult) -> String {
    let k = r.camera_matrix;
    let mut t = format!(
        "RMS reprojection error {:.3} px over {} views ({}x{} px)\n\
         fx {:.4}  fy {:.4}  cx {:.4}  cy {:.4} px\n\
         k1 {:.6}  k2 {:.6}  p1 {:.6}  p2 {:.6}  k3 {:.6}\n",
        r.rms_px,
        r.views_used,
        r.image_size[0],
        r.image_size[1],
        k[0][0],
        k[1][1],
        k[0][2],
        k[1][2],
        r.dist_coeffs[0],
        r.dist_coeffs[1],
        r.dist_coeffs[2],
        r.dist_coeffs[3],
        r.dist_coeffs[4]
    );
    for v in &r.per_view {
        t.push_str(&format!("  {:<24} {:.3} px\n", v.file, v.rms_px));
    }
    for v in &r.views_rejected {
        t.push_str(&format!("  {:<24} rejected: {}\n", v.file, v.reason));
    }
    t
}

/// The [camera] values a calibration sets.
fn camera_edits(r: &CalibrationResult) -> Vec<Edit> {
    let k = r.camera_matrix;
    let mut edits = vec![
        Edit::new("camera.width_px", f64::from(r.image_size[0]), 0),
        Edit::new("camera.height_px", f64::from(r.image_size[1]), 0),
        Edit::new("camera.fx_px", k[0][0], 4),
        Edit::new("camera.fy_px", k[1][1], 4),
        Edit::new("camera.cx_px", k[0][2], 4),
        Edit::new("camera.cy_px", k[1][2], 4),
    ];
    for (i, d) in r.dist_coeffs.iter().enumerate() {
        edits.push(Edit::new(format!("camera.distortion[{i}]"), *d, 6));
    }
    edits
}
