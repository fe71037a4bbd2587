//! The table and board pass: every pixel's ray meets the table plane (robot z = 0); there it
//! is a board square (box-filtered against the pixel's footprint, so edges are anti-aliased and
//! corners land where the model says) or the wood-textured table.

use super::RenderOptions;
use super::camera_model::RayTable;
use super::shading::Shading;
use crate::sim::board::BoardGeometry;
use crate::sim::rng::mix64;
use nalgebra::{Isometry3, Vector3};

/// Grain of the table texture along and across, mm, and its strength (fraction of the colour).
const GRAIN_ALONG_MM: f32 = 40.0;
const GRAIN_ACROSS_MM: f32 = 2.5;
const SPECKLE_MM: f32 = 1.5;
const TEXTURE_STRENGTH: f32 = 0.07;
/// Brightness of whatever lies beyond the table (no hit), fraction of the table colour.
const BACKDROP: f32 = 0.5;

/// Draws the table plane into `bgr` and writes the camera-frame depth (z) into `depth`.
pub fn draw_table(
    rays: &RayTable,
    camera_to_robot: &Isometry3<f64>,
    board: &BoardGeometry,
    shading: &Shading,
    options: &RenderOptions,
    bgr: &mut [u8],
    depth: &mut [f32],
) {
    let w = rays.width_px;
    let r = camera_to_robot.rotation.to_rotation_matrix();
    let r = r.matrix();
    let o = camera_to_robot.translation.vector;
    let board_from_robot = board.to_robot.inverse();
    let m = board_from_robot.rotation.to_rotation_matrix().matrix() * r;
    let c = board_from_robot * nalgebra::Point3::from(o);
    let (rz0, rz1, rz2) = (r[(2, 0)] as f32, r[(2, 1)] as f32, r[(2, 2)] as f32);
    let mm = |i: usize, j: usize| m[(i, j)] as f32;
    let (m00, m01, m02, m10, m11, m12) =
        (mm(0, 0), mm(0, 1), mm(0, 2), mm(1, 0), mm(1, 1), mm(1, 2));
    let (c0, c1, oz) = (c.x as f32, c.y as f32, o.z as f32);
    let sq = board.square_mm as f32;
    let inv_sq = 1.0 / sq;
    let (x0, x1, y0, y1) = board.outer_extent_mm();
    let (x0, x1, y0, y1) = (x0 as f32, x1 as f32, y0 as f32, y1 as f32);
    let margin = options.paper_margin_mm as f32;
    // Indices of the first and last square along x and y: their outer edges are not checker
    // edges (the paper continues light).
    let ix = (-1, board.squares_x as i64 - 2);
    let iy = (-1, board.squares_y as i64 - 2);

    let flat = shading.factor(&Vector3::z());
    let gain = shading.gain_bgr;
    let lit = |base: [u8; 3]| [0, 1, 2].map(|k| f32::from(base[k]) * (flat * gain[k]) as f32);
    let table = lit(options.table_bgr);
    let dark = lit(options.board_dark_bgr);
    let light = lit(options.board_light_bgr);
    let backdrop = [0, 1, 2].map(|k| f32::from(options.table_bgr[k]) * BACKDROP * gain[k] as f32);

    let mut prev_bx = vec![f32::NAN; w];
    let mut prev_by = vec![f32::NAN; w];
    for (row_xy, (row_bgr, row_depth)) in rays
        .xy
        .chunks_exact(2 * w)
        .zip(bgr.chunks_exact_mut(3 * w).zip(depth.chunks_exact_mut(w)))
    {
        let (mut left_bx, mut left_by) = (f32::NAN, f32::NAN);
        for u in 0..w {
            let x = row_xy[2 * u];
            let y = row_xy[2 * u + 1];
            let dz = rz0 * x + rz1 * y + rz2;
            let px = &mut row_bgr[3 * u..3 * u + 3];
            if dz > -1e-6 || oz <= 0.0 {
                px.copy_from_slice(&backdrop.map(to_u8));
                row_depth[u] = f32::INFINITY;
                left_bx = f32::NAN;
                prev_bx[u] = f32::NAN;
                continue;
            }
            let t = -oz / dz;
            let bx = c0 + t * (m00 * x + m01 * y + m02);
            let by = c1 + t * (m10 * x + m11 * y + m12);
            row_depth[u] = t;
            // Pixel footprint on the board along board x and y, mm.
            let fx = footprint(bx, left_bx, prev_bx[u]);
            let fy = footprint(by, left_by, prev_by[u]);
            left_bx = bx;
            left_by = by;
            prev_bx[u] = bx;
            prev_by[u] = by;

            let wood = table_texture(bx, by);
            let base = table.map(|c| c * (1.0 + TEXTURE_STRENGTH * wood));
            // The printed sheet: the squares inside a white margin.
            let paper = coverage(bx - x0 + margin, x1 + margin - bx, fx)
                * coverage(by - y0 + margin, y1 + margin - by, fy);
            let colour = if paper > 0.0 {
                let squares = coverage(bx - x0, x1 - bx, fx) * coverage(by - y0, y1 - by, fy);
                let dark_share = squares
                    * 0.5
                    * (1.0
                        + square_wave(bx * inv_sq, fx * inv_sq, ix)
                            * square_wave(by * inv_sq, fy * inv_sq, iy));
                let sheet = [0, 1, 2].map(|k| dark[k] * dark_share + light[k] * (1.0 - dark_share));
                [0, 1, 2].map(|k| sheet[k] * paper + base[k] * (1.0 - paper))
            } else {
                base
            };
            px.copy_from_slice(&colour.map(to_u8));
        }
    }
}

fn to_u8(v: f32) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// Change of a board coordinate to the left and the upper neighbour pixel, mm (at least a
/// thousandth of a millimetre so that filters stay finite).
fn footprint(here: f32, left: f32, up: f32) -> f32 {
    let dl = (here - left).abs();
    let du = (here - up).abs();
    let f = match (dl.is_nan(), du.is_nan()) {
        (false, false) => dl + du,
        (false, true) => 2.0 * dl,
        (true, false) => 2.0 * du,
        (true, true) => 1.0,
    };
    f.max(1e-3)
}

/// Box-filtered +-1 square wave of period two squares (s in squares, footprint f in squares):
/// +1 on even squares, ramping linearly across each edge between squares `first..=last`.
fn square_wave(s: f32, f: f32, (first, last): (i64, i64)) -> f32 {
    let floor = s.floor();
    let raw = floor as i64;
    let i = raw.clamp(first, last);
    let sign = if i.rem_euclid(2) == 0 { 1.0 } else { -1.0 };
    if raw != i {
        // Beyond the outer squares: the outer square's colour continues, without an edge.
        return sign;
    }
    let frac = s - floor;
    let low = if i > first { frac } else { f32::INFINITY };
    let high = if i < last { 1.0 - frac } else { f32::INFINITY };
    sign * (2.0 * low.min(high) / f).min(1.0)
}

/// Fraction of a pixel of footprint `f` inside an interval, from the distances to its ends.
fn coverage(to_low: f32, to_high: f32, f: f32) -> f32 {
    ((to_low.min(to_high)) / f + 0.5).clamp(0.0, 1.0)
}

/// A fixed wood-like texture in [-1, 1]: streaks along board x plus a fine speckle.
fn table_texture(bx: f32, by: f32) -> f32 {
    let cell = |a: f32, b: f32, salt: u64| {
        let h = mix64(
            (a.floor() as i64 as u64).wrapping_mul(0x9E37_79B9)
                ^ (b.floor() as i64 as u64).wrapping_mul(0x85EB_CA6B)
                ^ salt,
        );
        (h >> 40) as f32 * (2.0 / (1u64 << 24) as f32) - 1.0
    };
    0.7 * cell(bx / GRAIN_ALONG_MM, by / GRAIN_ACROSS_MM, 11)
        + 0.3 * cell(bx / SPECKLE_MM, by / SPECKLE_MM, 23)
}
