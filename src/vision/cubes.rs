//! From one colour class's cleaned mask to cube measurements: each blob's top face (its
//! most chromatic pixels: a high light makes the top brighter than any visible side), the face's
//! outline carried onto the plane of the cube tops through the undistorted pixel rays
//! (parallax-correct), and its centre, size, shape and yaw measured there.
//!
//! With `[vision] position_method = "eq16"` the same cubes are found (the top faces still decide
//! which blobs are cubes, and give the yaw), but each one's position is the paper's: the whole
//! blob's centroid corrected by equation 16 (see [`eq16_positions`]), kept for comparison.

use super::VisionError;
use super::color::{BgrRegion, Hsv};
use super::geometry::{BoardPose, Intrinsics, plane_above_board, ray_on_board_plane};
use super::masks::Filters;
use crate::config::{HsvRange, PositionMethod, Vision};
use nalgebra::{Isometry3, Point3, Vector3};
use opencv::core::{Mat, Point, Point2f, Rect, Scalar, Vector};
use opencv::prelude::*;

/// Pixels passed over at once when none of them can join a top.
const RUN: usize = 16;

/// A blob's box is padded by this fraction of its size to catch glare-washed parts of its top.
const GLARE_PAD_FRACTION: f64 = 0.15;

/// One cube seen in a frame (and as a recording keeps it: `frames.jsonl`'s detections).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Detection {
    pub color: String,
    /// The measured centre in the (distorted) image, px: the top face's, or with `eq16` where
    /// the corrected position projects.
    pub pixel: [f64; 2],
    /// Area of the whole blob (top and visible sides), px.
    pub area_px: f64,
    /// Heading of the faces about robot z (board pose known) or of the image axes (not),
    /// folded to [-45, 45), deg.
    pub yaw_deg: f64,
    /// Centre of the top face (with `eq16`: the corrected blob centroid on the plane of the
    /// cube tops), robot frame, mm; null without a board pose.
    pub robot_mm: Option<[f64; 3]>,
}

/// A blob of a cube's colour, as large as a cube's top would be there, in which no cube top
/// was found: its shape is not a cube's (cut by something in front of it, the jaws' fingers
/// say), so a cube may be hidden there. Not a detection: nothing is planned from it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MaybeHidden {
    pub color: String,
    /// The blob's centroid in the (distorted) image, px.
    pub pixel: [f64; 2],
    /// The blob's area, px.
    pub area_px: f64,
    /// The area a cube's top face would cover there, px (null without a board pose).
    pub cube_top_px: Option<f64>,
}

impl std::fmt::Display for MaybeHidden {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "a {} blob of {:.0} px at ({:.0}, {:.0}) has no cube's shape",
            self.color, self.area_px, self.pixel[0], self.pixel[1]
        )?;
        if let Some(top) = self.cube_top_px {
            write!(f, " (a cube's top there: {top:.0} px)")?;
        }
        write!(f, ": a cube may be hidden behind something")
    }
}

/// The geometry a frame is measured with.
pub struct Scene<'a> {
    pub intrinsics: &'a Intrinsics,
    /// Board pose in this frame; `None` measures in pixels only.
    pub pose: Option<BoardPose>,
    pub board_to_robot: Isometry3<f64>,
    pub settings: &'a Vision,
    /// The workspace outline on the board, board frame, mm: `eq16`'s top row and vertical span.
    pub workspace: [Point3<f64>; 4],
}

/// The measurement's buffers, kept from blob to blob.
#[derive(Debug, Default)]
pub struct MeasureScratch {
    mask: Vec<u8>,
    level: Vec<u16>,
    top: Vec<u8>,
    opened: Vec<u8>,
    filters: Filters,
    rows: RowScratch,
}

/// One class in the processed region of the frame.
pub struct ClassRegion<'a> {
    pub color: &'a str,
    pub windows: &'a [HsvRange],
    /// The cleaned class mask over `mask_rect` (0/255, row-major); the class has no pixel of
    /// the region outside it.
    pub mask: &'a [u8],
    /// Where the mask lies in the region, px.
    pub mask_rect: Rect,
    /// The region of the frame processed, and its pixels' V and lowest channel (row-major
    /// over the region).
    pub region: BgrRegion<'a>,
    pub v: &'a [u8],
    pub lo: &'a [u8],
    /// OpenCV's HSV conversion, for the saturation and hue of the blob's pixels.
    pub hsv: &'a Hsv,
}

impl ClassRegion<'_> {
    /// Where the region starts in the frame, px.
    fn offset(&self) -> Point {
        Point::new(self.region.x as i32, self.region.y as i32)
    }

    /// The cleaned mask over `rect` (region px), 0 outside `mask_rect`.
    fn mask_over(&self, rect: Rect, out: &mut Vec<u8>) {
        let m = self.mask_rect;
        out.clear();
        out.resize((rect.width * rect.height).max(0) as usize, 0);
        let (x0, x1) = (rect.x.max(m.x), (rect.x + rect.width).min(m.x + m.width));
        if x0 >= x1 {
            return;
        }
        let span = (x1 - x0) as usize;
        for y in rect.y.max(m.y)..(rect.y + rect.height).min(m.y + m.height) {
            let src = ((y - m.y) * m.width + x0 - m.x) as usize;
            let dst = ((y - rect.y) * rect.width + x0 - rect.x) as usize;
            if let (Some(d), Some(s)) =
                (out.get_mut(dst..dst + span), self.mask.get(src..src + span))
            {
                d.copy_from_slice(s);
            }
        }
    }
}

/// Measures the blobs of one class: the cubes into `out`, the blobs of a cube's size with no
/// cube's shape into `hidden`.
pub fn measure_class(
    scene: &Scene<'_>,
    class: &ClassRegion<'_>,
    scratch: &mut MeasureScratch,
    out: &mut Vec<Detection>,
    hidden: &mut Vec<MaybeHidden>,
) -> Result<(), VisionError> {
    let m = class.mask_rect;
    let mask = Mat::new_rows_cols_with_data(m.height, m.width, class.mask)?;
    // The contours in the region's pixels.
    let mut contours = Vector::<Vector<Point>>::new();
    opencv::imgproc::find_contours(
        &mask,
        &mut contours,
        opencv::imgproc::RETR_EXTERNAL,
        opencv::imgproc::CHAIN_APPROX_NONE,
        Point::new(m.x, m.y),
    )?;
    for contour in contours.iter() {
        let area_px = opencv::imgproc::contour_area(&contour, false)?;
        let rect = opencv::imgproc::bounding_rect(&contour)?;
        let (dets, size) = measure_blob(scene, class, scratch, &contour, rect, area_px)?;
        if dets.is_empty()
            && let Some(Sized {
                centroid,
                cube_top_px,
            }) = size
        {
            hidden.push(MaybeHidden {
                color: class.color.to_string(),
                pixel: centroid,
                area_px,
                cube_top_px,
            });
        }
        out.extend(dets);
    }
    Ok(())
}

/// A blob large enough to be a cube's: where it lies and what a cube's top would cover there.
struct Sized {
    /// Frame px.
    centroid: [f64; 2],
    cube_top_px: Option<f64>,
}

/// The cubes of one blob, placed by `[vision] position_method`, and whether the blob is large
/// enough to be a cube's.
fn measure_blob(
    scene: &Scene<'_>,
    class: &ClassRegion<'_>,
    scratch: &mut MeasureScratch,
    contour: &Vector<Point>,
    rect: Rect,
    area_px: f64,
) -> Result<(Vec<Detection>, Option<Sized>), VisionError> {
    let (dets, size) = find_tops(scene, class, scratch, contour, rect, area_px)?;
    let dets = match (scene.settings.position_method, scene.pose) {
        (PositionMethod::Eq16, Some(pose)) if !dets.is_empty() => {
            eq16_positions(scene, &pose, contour, class.offset(), dets)?
        }
        _ => dets,
    };
    Ok((dets, size))
}

/// The paper's vertical offset correction (its equation 16), on the cubes `dets` found in one
/// blob (`contour`, in the class mask's coordinates, `offset` px from the frame's origin):
///
///   c_y_corrected = c_y - max_err * (c_y - y_top) / H
///
/// with c the blob's centroid in the undistorted image, y_top the workspace's top row and H its
/// vertical span there (the squares' outline, as the original took the checkerboard's bounding
/// box at the survey pose). max_err (`eq16_max_err_mm`) is applied in mm, not pixels: along the
/// direction in which the image row grows on the plane of the cube tops at the centroid, so
/// "1 cm" means 1 cm wherever the cube stands. The original intersected the ray of the
/// corrected pixel with the board plane (Z = 0, its planar assumption), which adds the cube's
/// height parallax; here the ray meets the plane of the cube tops, as the top-face method's does.
///
/// Several cubes in one blob (touching cubes of one colour): each gets the centroid of the blob
/// pixels nearest its top face. The top face's yaw is kept (the original measured none).
fn eq16_positions(
    scene: &Scene<'_>,
    pose: &BoardPose,
    contour: &Vector<Point>,
    offset: Point,
    dets: Vec<Detection>,
) -> Result<Vec<Detection>, VisionError> {
    let intr = scene.intrinsics;
    // The workspace's rows in the undistorted image (a plane's outline stays a quadrilateral
    // there: its corners bound it).
    let rows: Vec<f64> = scene
        .workspace
        .iter()
        .map(|p| pose * p)
        .filter(|p| p.z > 1e-9)
        .map(|p| intr.lens.fy_px * p.y / p.z + intr.lens.cy_px)
        .collect();
    let y_top = rows.iter().copied().fold(f64::INFINITY, f64::min);
    let span = rows.iter().copied().fold(f64::NEG_INFINITY, f64::max) - y_top;
    if rows.len() < 4 || span <= 0.0 {
        // Part of the board behind the camera: no workspace rows to normalise by.
        return Ok(Vec::new());
    }
    // The blob's pixels, each given to the nearest cube's top face (frame px).
    let rect = opencv::imgproc::bounding_rect(contour)?;
    let blob = fill_contour(contour, rect)?;
    let (x0, y0) = (f64::from(rect.x + offset.x), f64::from(rect.y + offset.y));
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); dets.len()];
    let width = rect.width.max(1) as usize;
    for (i, _) in blob
        .data_bytes()?
        .iter()
        .enumerate()
        .filter(|(_, b)| **b != 0)
    {
        let (x, y) = (x0 + (i % width) as f64, y0 + (i / width) as f64);
        let nearest = dets
            .iter()
            .map(|d| (d.pixel[0] - x).hypot(d.pixel[1] - y))
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k);
        if let Some(sum) = nearest.and_then(|k| sums.get_mut(k)) {
            sum.0 += x;
            sum.1 += y;
            sum.2 += 1;
        }
    }
    // The original undistorted the frame and took the blob's moments there; the centroid of
    // the distorted blob, undistorted as a point, differs from that by far less than a pixel.
    let centroids: Vec<[f64; 2]> = sums
        .iter()
        .map(|&(sx, sy, n)| [sx / n.max(1) as f64, sy / n.max(1) as f64])
        .collect();
    let ideal = intr.undistort_px(&centroids)?;
    let z = plane_above_board(pose, scene.settings.cube_size_mm);
    let mut out = Vec::new();
    for ((mut d, c), &(_, _, n)) in dets.into_iter().zip(&ideal).zip(&sums) {
        if n == 0 {
            continue;
        }
        let (Some(here), Some(below)) = (
            ray_on_board_plane(intr, pose, *c, z),
            ray_on_board_plane(intr, pose, [c[0], c[1] + 1.0], z),
        ) else {
            continue;
        };
        let Some(down) = (below - here).try_normalize(1e-12) else {
            continue;
        };
        let shift_mm = scene.settings.eq16_max_err_mm * (c[1] - y_top) / span;
        let corrected = here - down * shift_mm;
        let robot = scene.board_to_robot * corrected;
        d.pixel = intr.project(&(pose * corrected)).unwrap_or([f64::NAN; 2]);
        d.robot_mm = Some([robot.x, robot.y, robot.z]);
        out.push(d);
    }
    Ok(out)
}

/// The top faces of one blob, each placed at its own centre, and the blob's size when it is
/// large enough to be a cube's (the area window without a board pose).
fn find_tops(
    scene: &Scene<'_>,
    class: &ClassRegion<'_>,
    scratch: &mut MeasureScratch,
    contour: &Vector<Point>,
    rect: Rect,
    area_px: f64,
) -> Result<(Vec<Detection>, Option<Sized>), VisionError> {
    let s = scene.settings;
    let offset = class.offset();
    let m = opencv::imgproc::moments(contour, false)?;
    let centroid = (m.m00 > 0.0).then(|| {
        [
            m.m10 / m.m00 + f64::from(offset.x),
            m.m01 / m.m00 + f64::from(offset.y),
        ]
    });
    let (min_part_px, size) = match scene.pose {
        None => {
            if !(s.whole_image_area_px[0]..=s.whole_image_area_px[1]).contains(&area_px) {
                return Ok((Vec::new(), None));
            }
            let size = centroid.map(|centroid| Sized {
                centroid,
                cube_top_px: None,
            });
            (0.0, size)
        }
        Some(pose) => {
            let Some(centroid) = centroid else {
                return Ok((Vec::new(), None));
            };
            let expected = expected_footprint_px(scene, &pose, centroid)?;
            if area_px < s.blob_min_footprint_ratio * expected {
                return Ok((Vec::new(), None));
            }
            let size = Sized {
                centroid,
                cube_top_px: Some(expected),
            };
            (s.blob_min_footprint_ratio * expected, Some(size))
        }
    };
    let dets = tops_of(scene, class, scratch, contour, rect, area_px, min_part_px)?;
    Ok((dets, size))
}

/// `find_tops`'s search for the top faces in a blob of a cube's size.
#[allow(clippy::too_many_arguments)]
fn tops_of(
    scene: &Scene<'_>,
    class: &ClassRegion<'_>,
    scratch: &mut MeasureScratch,
    contour: &Vector<Point>,
    rect: Rect,
    area_px: f64,
    min_part_px: f64,
) -> Result<Vec<Detection>, VisionError> {
    let s = scene.settings;
    let (color, offset) = (class.color, class.offset());
    // The box around the blob, padded: glare may have washed a corner of the top out of
    // the class mask.
    let pad = ((f64::from(rect.width.max(rect.height)) * GLARE_PAD_FRACTION).ceil()) as i32;
    let (rw, rh) = (class.region.width as i32, class.region.height as i32);
    let rect = pad_rect(rect, pad, rw, rh);
    // The blob alone (other blobs may share its bounding box).
    let blob = fill_contour(contour, rect)?;
    let MeasureScratch {
        mask: mask_b,
        level,
        top,
        opened,
        filters,
        rows,
    } = scratch;
    class.mask_over(rect, mask_b);
    let blob_b = blob.data_bytes()?;
    let (hist, count) = chroma_levels(class, s, rect, blob_b, mask_b, level, rows);
    if count == 0 {
        return Ok(Vec::new());
    }
    let otsu = otsu_from_histogram(&hist, count as f64);
    let at = ((count - 1) as f64 * s.top_face_chroma_percentile).round() as usize;
    let bright = nth_of_histogram(&hist, at);
    let ratio_threshold = s.top_face_chroma_ratio * f64::from(bright);
    // Otsu separates the top from the sides; the fixed ratio of the brightest V is the
    // second try. A glare spot lifts part of a top far above the rest: then the V levels of
    // the blob are scanned for the split whose top face has the cube's size on its plane.
    let mut candidates = vec![otsu.min(ratio_threshold), ratio_threshold];
    candidates.extend((1..10).map(|d| f64::from(nth_of_histogram(&hist, (count - 1) * d / 10))));
    // Touching cubes of one colour make one blob: every bright part is a candidate top.
    // Rank the splits by tops of the right size, then by valid tops, then by closeness.
    let mut best: Option<((usize, usize, f64), Vec<Detection>)> = None;
    let origin = Point::new(rect.x + offset.x, rect.y + offset.y);
    top.resize(level.len(), 0);
    for threshold in candidates {
        // chroma >= threshold, as a level (1 + chroma; 0 never joins).
        let min_level = threshold.max(0.0).ceil().min(256.0) as u16 + 1;
        for (t, &l) in top.iter_mut().zip(level.iter()) {
            *t = if l >= min_level { 255 } else { 0 };
        }
        let size = (rect.width as usize, rect.height as usize);
        let parts = bright_parts(top, size, origin, filters, opened)?;
        let Some(pose) = scene.pose else {
            let largest = parts.into_iter().max_by(|a, b| a.0.total_cmp(&b.0));
            return match largest {
                Some((_, face)) => Ok(measure_in_pixels(color, &face, area_px)?
                    .into_iter()
                    .collect()),
                None => Ok(Vec::new()),
            };
        };
        let (mut good, mut dets, mut miss_sum, mut all_good) = (0, Vec::new(), 0.0, true);
        for (part_px, face) in parts {
            if part_px < min_part_px {
                continue;
            }
            match measure_on_plane(scene, &pose, color, &face, area_px)? {
                Some((d, ratio)) => {
                    let miss = (ratio - 1.0).abs();
                    if miss <= s.top_area_good_tolerance {
                        good += 1;
                    } else {
                        all_good = false;
                    }
                    miss_sum += miss;
                    dets.push(d);
                }
                None => all_good = false,
            }
        }
        if all_good && !dets.is_empty() {
            return Ok(dets);
        }
        let rank = (good, dets.len(), -miss_sum);
        let better = best.as_ref().is_none_or(|(r, _)| {
            (rank.0, rank.1)
                .cmp(&(r.0, r.1))
                .then(rank.2.total_cmp(&r.2))
                .is_gt()
        });
        if better {
            best = Some((rank, dets));
        }
    }
    Ok(best.map(|(_, d)| d).unwrap_or_default())
}

/// Per pixel of the box `rect` (region px): 1 + its chroma where it may join a top, 0 where
/// it never does (`level`); and the histogram of the chroma of the blob's own pixels (`blob`
/// and `mask` set), with their count. Otsu, the percentile and the deciles all read that.
///
/// The split uses chroma (max - min of B, G, R = S * V / 255): a face's shading scales it,
/// while additive glare leaves it unchanged (it lifts V and lowers S together); glare's pixels,
/// of the class's hue and at least `glare_min_saturation`, may join a top.
fn chroma_levels(
    class: &ClassRegion<'_>,
    s: &Vision,
    rect: Rect,
    blob: &[u8],
    mask: &[u8],
    level: &mut Vec<u16>,
    rows: &mut RowScratch,
) -> ([u64; 256], usize) {
    let hues: [bool; 256] = std::array::from_fn(|h| {
        class
            .windows
            .iter()
            .any(|w| (usize::from(w.h[0])..=usize::from(w.h[1])).contains(&h))
    });
    let w = rect.width.max(1) as usize;
    level.clear();
    level.resize(w * rect.height.max(0) as usize, 0);
    rows.flags.clear();
    rows.flags.resize(w, 0);
    // S >= glare_min_saturation needs diff * 255 >= (it - 1) * v at least.
    let floor = u16::from(s.glare_min_saturation.saturating_sub(1));
    // Four histograms, one for each pixel column mod 4: a face's pixels share a few levels,
    // and one count per pixel in one histogram would wait on the last store to the same bin.
    let mut counts = [[0u32; 256]; 4];
    let bands = level
        .chunks_exact_mut(w)
        .zip(blob.chunks_exact(w).zip(mask.chunks_exact(w)));
    for (y, (lrow, (brow, mrow))) in bands.enumerate() {
        let row = class.region.row(rect.y as usize + y);
        let bytes = row
            .get(rect.x as usize * 3..(rect.x as usize + w) * 3)
            .unwrap_or(&[]);
        let at = (rect.y as usize + y) * class.region.width + rect.x as usize;
        let v = class.v.get(at..at + w).unwrap_or(&[]);
        let lo = class.lo.get(at..at + w).unwrap_or(&[]);
        let flags = &mut rows.flags;
        // 1 inside the blob, 2 where glare may have washed the class's colour, else 0.
        let pixels = flags.iter_mut().zip(brow.iter().zip(mrow));
        for ((f, (&b, &m)), (&v, &l)) in pixels.zip(v.iter().zip(lo)) {
            *f = (u8::from(b != 0) & u8::from(m != 0))
                | (u8::from(u16::from(v - l) * 255 >= floor * u16::from(v)) << 1);
        }
        let (pixels, _) = bytes.as_chunks::<3>();
        // Runs of pixels neither inside nor washed are passed over at once.
        for (run, fl) in flags.chunks(RUN).enumerate() {
            if fl.iter().fold(0, |a, &f| a | f) == 0 {
                continue;
            }
            for (j, &f) in fl.iter().enumerate() {
                let x = run * RUN + j;
                let (Some(l), Some(&v), Some(&lo), Some(&p)) =
                    (lrow.get_mut(x), v.get(x), lo.get(x), pixels.get(x))
                else {
                    continue;
                };
                if f == 0 {
                    continue;
                }
                let diff = v - lo;
                let sat = class.hsv.saturation(v, diff);
                let chroma = (u16::from(sat) * u16::from(v) / 255) as u8;
                if f & 1 != 0 {
                    if let Some(n) = counts
                        .get_mut(x % 4)
                        .and_then(|c| c.get_mut(usize::from(chroma)))
                    {
                        *n += 1;
                    }
                    *l = u16::from(chroma) + 1;
                } else if sat >= s.glare_min_saturation
                    && hues
                        .get(usize::from(class.hsv.hue(p, v, diff)))
                        .is_some_and(|&h| h)
                {
                    *l = u16::from(chroma) + 1;
                }
            }
        }
    }
    let mut hist = [0u64; 256];
    for c in &counts {
        for (h, &n) in hist.iter_mut().zip(c) {
            *h += u64::from(n);
        }
    }
    let count = hist.iter().sum::<u64>() as usize;
    (hist, count)
}

/// One row's buffer for `chroma_levels`.
#[derive(Debug, Default)]
pub struct RowScratch {
    flags: Vec<u8>,
}

/// External contours of `mask` (`size` px) after a 3 x 3 opening, shifted by `offset`, with
/// their areas.
fn bright_parts(
    mask: &[u8],
    size: (usize, usize),
    offset: Point,
    filters: &mut Filters,
    open: &mut Vec<u8>,
) -> Result<Vec<(f64, Vector<Point>)>, VisionError> {
    filters.open(mask, size, 3, open);
    let open = Mat::new_rows_cols_with_data(size.1 as i32, size.0 as i32, open.as_slice())?;
    // The simple chain keeps every corner of the pixel outline (the same polygon, far fewer
    // points to undistort and carry onto the plane).
    let mut parts = Vector::<Vector<Point>>::new();
    opencv::imgproc::find_contours(
        &open,
        &mut parts,
        opencv::imgproc::RETR_EXTERNAL,
        opencv::imgproc::CHAIN_APPROX_SIMPLE,
        offset,
    )?;
    let mut out = Vec::new();
    for p in parts.iter() {
        out.push((opencv::imgproc::contour_area(&p, false)?, p));
    }
    Ok(out)
}

/// The `k`-th smallest (from 0) of the values counted in `hist` (255 past the end).
fn nth_of_histogram(hist: &[u64; 256], k: usize) -> u8 {
    let mut seen = 0u64;
    for (v, &n) in hist.iter().enumerate() {
        seen += n;
        if seen > k as u64 {
            return v as u8;
        }
    }
    u8::MAX
}

/// Otsu's threshold of 8-bit values: the lowest value of the upper class.
pub fn otsu_threshold(values: &[u8]) -> f64 {
    let mut hist = [0u64; 256];
    for &v in values {
        if let Some(count) = hist.get_mut(usize::from(v)) {
            *count += 1;
        }
    }
    otsu_from_histogram(&hist, values.len() as f64)
}

/// Otsu's threshold from a histogram of `total` values.
fn otsu_from_histogram(hist: &[u64; 256], total: f64) -> f64 {
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &n)| i as f64 * n as f64)
        .sum();
    let (mut w0, mut sum0, mut best, mut at) = (0.0, 0.0, -1.0, 0usize);
    for (t, &n) in hist.iter().enumerate() {
        w0 += n as f64;
        sum0 += t as f64 * n as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let m0 = sum0 / w0;
        let m1 = (sum_all - sum0) / w1;
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            at = t;
        }
    }
    at as f64 + 1.0
}

/// `rect` grown by `pad` on every side, inside a `w` x `h` image.
fn pad_rect(rect: Rect, pad: i32, w: i32, h: i32) -> Rect {
    let (x0, y0) = ((rect.x - pad).max(0), (rect.y - pad).max(0));
    let (x1, y1) = (
        (rect.x + rect.width + pad).min(w),
        (rect.y + rect.height + pad).min(h),
    );
    Rect::new(x0, y0, (x1 - x0).max(0), (y1 - y0).max(0))
}

/// Pixel area a cube's top face would cover around image point `c` (distorted px).
fn expected_footprint_px(
    scene: &Scene<'_>,
    pose: &BoardPose,
    c: [f64; 2],
) -> Result<f64, VisionError> {
    let z = plane_above_board(pose, scene.settings.cube_size_mm);
    let ideal = scene.intrinsics.undistort_px(&[c])?;
    let Some(centre) = ideal
        .first()
        .and_then(|p| ray_on_board_plane(scene.intrinsics, pose, *p, z))
    else {
        return Ok(0.0);
    };
    let h = scene.settings.cube_size_mm / 2.0;
    let px: Vec<[f64; 2]> = [(-h, -h), (h, -h), (h, h), (-h, h)]
        .iter()
        .filter_map(|&(dx, dy)| {
            scene
                .intrinsics
                .project(&(pose * (centre + Vector3::new(dx, dy, 0.0))))
        })
        .collect();
    Ok(shoelace(&px).abs())
}

fn measure_on_plane(
    scene: &Scene<'_>,
    pose: &BoardPose,
    color: &str,
    face: &Vector<Point>,
    area_px: f64,
) -> Result<Option<(Detection, f64)>, VisionError> {
    let s = scene.settings;
    let z = plane_above_board(pose, s.cube_size_mm);
    let pixels: Vec<[f64; 2]> = face
        .iter()
        .map(|p| [f64::from(p.x), f64::from(p.y)])
        .collect();
    let ideal = scene.intrinsics.undistort_px(&pixels)?;
    let plane: Vec<[f64; 2]> = ideal
        .iter()
        .filter_map(|p| ray_on_board_plane(scene.intrinsics, pose, *p, z))
        .map(|p| [p.x, p.y])
        .collect();
    if plane.len() < 3 {
        return Ok(None);
    }
    let area = shoelace(&plane).abs();
    let face_mm2 = s.cube_size_mm * s.cube_size_mm;
    let ratio = area / face_mm2;
    if !(s.top_area_ratio[0]..=s.top_area_ratio[1]).contains(&ratio) {
        return Ok(None);
    }
    let pts: Vector<Point2f> = plane
        .iter()
        .map(|p| Point2f::new(p[0] as f32, p[1] as f32))
        .collect();
    let r = opencv::imgproc::min_area_rect(&pts)?;
    let (w, h) = (f64::from(r.size.width), f64::from(r.size.height));
    if w <= 0.0
        || h <= 0.0
        || w.max(h) / w.min(h) > s.top_aspect_max
        || area / (w * h) < s.top_fill_min
    {
        return Ok(None);
    }
    let Some(c) = polygon_centroid(&plane) else {
        return Ok(None);
    };
    let centre_board = Point3::new(c[0], c[1], z);
    let robot = scene.board_to_robot * centre_board;
    let a = f64::from(r.angle).to_radians();
    let dir = scene.board_to_robot.rotation * Vector3::new(a.cos(), a.sin(), 0.0);
    let yaw = fold_quarter_deg(dir.y.atan2(dir.x).to_degrees());
    let pixel = scene
        .intrinsics
        .project(&(pose * centre_board))
        .unwrap_or([f64::NAN; 2]);
    Ok(Some((
        Detection {
            color: color.to_string(),
            pixel,
            area_px,
            yaw_deg: yaw,
            robot_mm: Some([robot.x, robot.y, robot.z]),
        },
        ratio,
    )))
}

fn measure_in_pixels(
    color: &str,
    face: &Vector<Point>,
    area_px: f64,
) -> Result<Option<Detection>, VisionError> {
    let m = opencv::imgproc::moments(face, false)?;
    if m.m00 <= 0.0 {
        return Ok(None);
    }
    let pts: Vector<Point2f> = face
        .iter()
        .map(|p| Point2f::new(p.x as f32, p.y as f32))
        .collect();
    let r = opencv::imgproc::min_area_rect(&pts)?;
    Ok(Some(Detection {
        color: color.to_string(),
        pixel: [m.m10 / m.m00, m.m01 / m.m00],
        area_px,
        yaw_deg: fold_quarter_deg(f64::from(r.angle)),
        robot_mm: None,
    }))
}

/// Signed area of a polygon (shoelace).
pub fn shoelace(p: &[[f64; 2]]) -> f64 {
    p.iter()
        .zip(p.iter().cycle().skip(1))
        .map(|(a, b)| a[0] * b[1] - b[0] * a[1])
        .sum::<f64>()
        / 2.0
}

/// Area centroid of a simple polygon.
pub fn polygon_centroid(p: &[[f64; 2]]) -> Option<[f64; 2]> {
    let a = shoelace(p);
    if a.abs() < 1e-9 {
        return None;
    }
    let (mut cx, mut cy) = (0.0, 0.0);
    for (u, v) in p.iter().zip(p.iter().cycle().skip(1)) {
        let cross = u[0] * v[1] - v[0] * u[1];
        cx += (u[0] + v[0]) * cross;
        cy += (u[1] + v[1]) * cross;
    }
    Some([cx / (6.0 * a), cy / (6.0 * a)])
}

/// An angle of a square's faces folded to [-45, 45) deg.
pub fn fold_quarter_deg(deg: f64) -> f64 {
    (deg + 45.0).rem_euclid(90.0) - 45.0
}

/// `contour` filled (255) in a mask the size of `rect`, drawn in `rect`'s coordinates.
fn fill_contour(contour: &Vector<Point>, rect: opencv::core::Rect) -> opencv::Result<Mat> {
    let mut blob = Mat::zeros(rect.height, rect.width, opencv::core::CV_8UC1)?.to_mat()?;
    let mut one = Vector::<Vector<Point>>::new();
    one.push(contour.clone());
    opencv::imgproc::draw_contours(
        &mut blob,
        &one,
        0,
        Scalar::all(255.0),
        opencv::imgproc::FILLED,
        opencv::imgproc::LINE_8,
        &opencv::core::no_array(),
        i32::MAX,
        Point::new(-rect.x, -rect.y),
    )?;
    Ok(blob)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_ranks_match_a_sort() {
        let v: Vec<u8> = (0..1000u32).map(|i| ((i * 7919) % 251) as u8).collect();
        let mut hist = [0u64; 256];
        for &x in &v {
            hist[usize::from(x)] += 1;
        }
        let mut sorted = v.clone();
        sorted.sort_unstable();
        for k in [0, 1, 499, 500, 950, 999] {
            assert_eq!(nth_of_histogram(&hist, k), sorted[k], "{k}");
        }
    }

    #[test]
    fn otsu_splits_two_levels() {
        let mut v = vec![70u8; 400];
        v.extend(std::iter::repeat_n(120u8, 300));
        v.extend(std::iter::repeat_n(190u8, 100));
        let t = otsu_threshold(&v);
        assert!(t > 70.0 && t <= 120.0, "{t}");
    }

    #[test]
    fn centroid_and_area_of_a_square_and_folding() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert_eq!(shoelace(&sq), 4.0);
        assert_eq!(polygon_centroid(&sq), Some([1.0, 1.0]));
        assert!((fold_quarter_deg(80.0) + 10.0).abs() < 1e-12);
        assert!((fold_quarter_deg(-50.0) - 40.0).abs() < 1e-12);
        assert!((fold_quarter_deg(45.0) + 45.0).abs() < 1e-12);
    }
}
