//! Camera calibration from chessboard views: sub-pixel corners, `calibrateCamera`, per-view
//! reprojection errors, and views rejected with a reason (board not found, outlier).

use super::VisionError;
use crate::config::Calibration;
use opencv::core::{Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;

/// cornerSubPix and calibrateCamera stopping rules (OpenCV's sample values).
const SUBPIX_ITERATIONS: i32 = 30;
const SUBPIX_EPS: f64 = 1e-3;
const CALIB_ITERATIONS: i32 = 100;
const CALIB_EPS: f64 = 1e-9;

/// One view handed in: its name (for the report) and its grey image.
pub struct View {
    pub name: String,
    pub gray: Mat,
}

/// The chessboard: inner corners per row and per column, and the square size.
#[derive(Debug, Clone, Copy)]
pub struct Pattern {
    pub cols: u32,
    pub rows: u32,
    pub square_mm: f64,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Rejected {
    pub file: String,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ViewError {
    pub file: String,
    pub rms_px: f64,
}

/// The result, in the JSON contract's shape.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CalibrationResult {
    pub rms_px: f64,
    pub camera_matrix: [[f64; 3]; 3],
    /// k1, k2, p1, p2, k3.
    pub dist_coeffs: [f64; 5],
    pub image_size: [u32; 2],
    pub views_used: usize,
    pub views_rejected: Vec<Rejected>,
    pub per_view: Vec<ViewError>,
}

#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error("{0}")]
    OpenCv(#[from] VisionError),
    #[error(
        "only {usable} usable view(s) with the {cols}x{rows} chessboard (at least {needed} needed); rejected: {rejected}"
    )]
    TooFewViews {
        usable: usize,
        needed: usize,
        cols: u32,
        rows: u32,
        rejected: String,
    },
    #[error("mixed image sizes: {first} is {a_w}x{a_h} px but {other} is {b_w}x{b_h} px")]
    MixedSizes {
        first: String,
        a_w: i32,
        a_h: i32,
        other: String,
        b_w: i32,
        b_h: i32,
    },
}

impl From<opencv::Error> for CalibrationError {
    fn from(e: opencv::Error) -> Self {
        CalibrationError::OpenCv(VisionError::OpenCv(e))
    }
}

/// Calibrates from `views` (all the same size).
pub fn calibrate(
    views: &[View],
    pattern: Pattern,
    settings: &Calibration,
) -> Result<CalibrationResult, CalibrationError> {
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    let size = check_sizes(views)?;
    let mut rejected = Vec::new();
    let mut found: Vec<(String, Vector<Point2f>)> = Vec::new();
    for view in views {
        match find_corners(&view.gray, pattern, settings)? {
            Some(c) => found.push((view.name.clone(), c)),
            None => rejected.push(Rejected {
                file: view.name.clone(),
                reason: format!("no {}x{} chessboard found", pattern.cols, pattern.rows),
            }),
        }
    }
    let mut fit = fit_views(&found, pattern, size, settings, &rejected)?;
    // Outliers: far above the typical view's error, and large in absolute terms.
    let mut errors: Vec<f64> = fit.per_view.iter().map(|v| v.rms_px).collect();
    errors.sort_by(f64::total_cmp);
    let median = errors.get(errors.len() / 2).copied().unwrap_or(0.0);
    let limit = (settings.outlier_ratio * median).max(settings.outlier_min_px);
    let outliers: Vec<String> = fit
        .per_view
        .iter()
        .filter(|v| v.rms_px > limit)
        .map(|v| v.file.clone())
        .collect();
    if !outliers.is_empty() && found.len() - outliers.len() >= settings.min_views as usize {
        for v in fit.per_view.iter().filter(|v| v.rms_px > limit) {
            rejected.push(Rejected {
                file: v.file.clone(),
                reason: format!(
                    "outlier: reprojection RMS {:.3} px is above {limit:.3} px ({}x the median {median:.3} px)",
                    v.rms_px, settings.outlier_ratio
                ),
            });
        }
        found.retain(|(name, _)| !outliers.contains(name));
        fit = fit_views(&found, pattern, size, settings, &rejected)?;
    }
    fit.views_rejected = rejected;
    Ok(fit)
}

fn fit_views(
    found: &[(String, Vector<Point2f>)],
    pattern: Pattern,
    size: Size,
    settings: &Calibration,
    rejected: &[Rejected],
) -> Result<CalibrationResult, CalibrationError> {
    if found.len() < settings.min_views as usize {
        return Err(CalibrationError::TooFewViews {
            usable: found.len(),
            needed: settings.min_views as usize,
            cols: pattern.cols,
            rows: pattern.rows,
            rejected: if rejected.is_empty() {
                "none".into()
            } else {
                rejected
                    .iter()
                    .map(|r| format!("{} ({})", r.file, r.reason))
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        });
    }
    let board: Vector<Point3f> = (0..pattern.rows)
        .flat_map(|j| (0..pattern.cols).map(move |i| (i, j)))
        .map(|(i, j)| {
            Point3f::new(
                (f64::from(i) * pattern.square_mm) as f32,
                (f64::from(j) * pattern.square_mm) as f32,
                0.0,
            )
        })
        .collect();
    let mut object = Vector::<Vector<Point3f>>::new();
    let mut image = Vector::<Vector<Point2f>>::new();
    for (_, c) in found {
        object.push(board.clone());
        image.push(c.clone());
    }
    let mut k = Mat::default();
    let mut d = Mat::default();
    let mut rvecs = Vector::<Mat>::new();
    let mut tvecs = Vector::<Mat>::new();
    let rms = opencv::calib3d::calibrate_camera(
        &object,
        &image,
        size,
        &mut k,
        &mut d,
        &mut rvecs,
        &mut tvecs,
        0,
        TermCriteria::new(
            opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
            CALIB_ITERATIONS,
            CALIB_EPS,
        )?,
    )?;
    let mut per_view = Vec::new();
    for (n, (name, corners)) in found.iter().enumerate() {
        let mut projected = Vector::<Point2f>::new();
        opencv::calib3d::project_points(
            &board,
            &rvecs.get(n)?,
            &tvecs.get(n)?,
            &k,
            &d,
            &mut projected,
            &mut Mat::default(),
            0.0,
        )?;
        let sq: f64 = corners
            .iter()
            .zip(projected.iter())
            .map(|(a, b)| f64::from(a.x - b.x).powi(2) + f64::from(a.y - b.y).powi(2))
            .sum();
        per_view.push(ViewError {
            file: name.clone(),
            rms_px: (sq / corners.len().max(1) as f64).sqrt(),
        });
    }
    let mut camera_matrix = [[0.0; 3]; 3];
    for (i, row) in camera_matrix.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = *k.at_2d::<f64>(i as i32, j as i32)?;
        }
    }
    let mut dist_coeffs = [0.0; 5];
    let n = d.total();
    for (i, v) in dist_coeffs.iter_mut().enumerate().take(n) {
        *v = *d.at::<f64>(i as i32)?;
    }
    Ok(CalibrationResult {
        rms_px: rms,
        camera_matrix,
        dist_coeffs,
        image_size: [size.width as u32, size.height as u32],
        views_used: found.len(),
        views_rejected: Vec::new(),
        per_view,
    })
}

fn check_sizes(views: &[View]) -> Result<Size, CalibrationError> {
    let mut first: Option<(&str, Size)> = None;
    for v in views {
        let s = Size::new(v.gray.cols(), v.gray.rows());
        match first {
            None => first = Some((&v.name, s)),
            Some((name, f)) if f != s => {
                return Err(CalibrationError::MixedSizes {
                    first: name.to_string(),
                    a_w: f.width,
                    a_h: f.height,
                    other: v.name.clone(),
                    b_w: s.width,
                    b_h: s.height,
                });
            }
            Some(_) => {}
        }
    }
    Ok(first.map_or(Size::new(0, 0), |(_, s)| s))
}

/// The pattern's inner corners refined to sub-pixel accuracy, if the board is found.
pub fn find_corners(
    gray: &Mat,
    pattern: Pattern,
    settings: &Calibration,
) -> Result<Option<Vector<Point2f>>, VisionError> {
    let size = Size::new(pattern.cols as i32, pattern.rows as i32);
    let mut corners = Vector::<Point2f>::new();
    let flags =
        opencv::calib3d::CALIB_CB_ADAPTIVE_THRESH | opencv::calib3d::CALIB_CB_NORMALIZE_IMAGE;
    if !opencv::calib3d::find_chessboard_corners(gray, size, &mut corners, flags)? {
        return Ok(None);
    }
    let w = settings.subpix_window_px as i32;
    opencv::imgproc::corner_sub_pix(
        gray,
        &mut corners,
        Size::new(w, w),
        Size::new(-1, -1),
        TermCriteria::new(
            opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
            SUBPIX_ITERATIONS,
            SUBPIX_EPS,
        )?,
    )?;
    Ok(Some(corners))
}
