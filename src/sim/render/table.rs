//! The table and board pass: every pixel's ray meets the table plane (robot z = 0); there it
//! is a board square (box-filtered against the pixel's footprint, so edges are anti-aliased and
//! corners land where the model says) or the wood-textured table.

use super::RenderOptions;
use super::markers::MarkerSheet;
use super::rays::RayTable;
use super::shading::{Shading, zip3};
use crate::sim::rng::mix64;
use crate::workspace::BoardGeometry;
use nalgebra::{Isometry3, Vector3};

/// Length of the table grain's streaks along board x and side of a texture cell, mm, and the
/// texture's strength (fraction of the colour).
const GRAIN_ALONG_MM: f32 = 40.0;
const SPECKLE_MM: f32 = 2.0;
const TEXTURE_STRENGTH: f32 = 0.07;
/// Beyond this distance outside the sheet no pixel's footprint reaches it, mm (footprints near
/// the board are a millimetre or two).
const SHEET_GUARD_MM: f32 = 10.0;
/// Brightness of whatever lies beyond the table (no hit), fraction of the table colour.
const BACKDROP: f32 = 0.5;

/// Draws the table plane into `bgr` and writes the camera-frame depth (z) into `depth`.
#[allow(clippy::too_many_arguments)]
pub fn draw_table(
    rays: &RayTable,
    camera_to_robot: &Isometry3<f64>,
    board: &BoardGeometry,
    shading: &Shading,
    options: &RenderOptions,
    markers: &MarkerSheet,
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
    let (rz0, rz1, rz2) = (r.m31 as f32, r.m32 as f32, r.m33 as f32);
    let (m00, m01, m02, m10, m11, m12) = (
        m.m11 as f32,
        m.m12 as f32,
        m.m13 as f32,
        m.m21 as f32,
        m.m22 as f32,
        m.m23 as f32,
    );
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
    let lit = |base: [u8; 3]| zip3(base, gain, |b, g| f32::from(b) * (flat * g) as f32);
    let table = lit(options.table_bgr);
    let dark = lit(options.board_dark_bgr);
    let light = lit(options.board_light_bgr);
    let backdrop = zip3(options.table_bgr, gain, |b, g| {
        f32::from(b) * BACKDROP * g as f32
    });

    let (dark_u8, light_u8) = (dark.map(to_u8), light.map(to_u8));
    let tile = wood_tile();
    // The lit table colour for every texture level (indexed by the level's byte).
    let wood_bgr: [[u8; 3]; 256] = std::array::from_fn(|b| {
        let shade = 1.0 + TEXTURE_STRENGTH * f32::from(b as u8 as i8) * (1.0 / 127.0);
        table.map(|c| to_u8(c * shade))
    });
    let mut prev_bx = vec![f32::NAN; w];
    let mut prev_by = vec![f32::NAN; w];
    let mut row_bx = vec![f32::NAN; w];
    let mut row_by = vec![f32::NAN; w];
    for (row_xy, (row_bgr, row_depth)) in rays
        .xy
        .chunks_exact(2 * w)
        .zip(bgr.chunks_exact_mut(3 * w).zip(depth.chunks_exact_mut(w)))
    {
        // Pass 1, branch-free (vectorises): where each ray meets the table, in board mm.
        for (((xy, d), bx), by) in row_xy
            .chunks_exact(2)
            .zip(row_depth.iter_mut())
            .zip(row_bx.iter_mut())
            .zip(row_by.iter_mut())
        {
            let &[x, y] = xy else { continue };
            let dz = rz0 * x + rz1 * y + rz2;
            let t = -oz / dz;
            let hit = dz < -1e-6 && oz > 0.0;
            *d = if hit { t } else { f32::INFINITY };
            *bx = if hit {
                c0 + t * (m00 * x + m01 * y + m02)
            } else {
                f32::NAN
            };
            *by = if hit {
                c1 + t * (m10 * x + m11 * y + m12)
            } else {
                f32::NAN
            };
        }
        // Pass 2: colour, filtering the board against each pixel's footprint.
        // A neighbour's board coordinate; NaN (sharp) outside the row.
        let at = |row: &[f32], i: usize| row.get(i).copied().unwrap_or(f32::NAN);
        let pixels = row_bgr
            .chunks_exact_mut(3)
            .zip(row_depth.iter())
            .zip(row_bx.iter().zip(row_by.iter()))
            .zip(prev_bx.iter().zip(prev_by.iter()))
            .enumerate();
        for (u, (((px, &depth_px), (&bx, &by)), (&prev_x, &prev_y))) in pixels {
            if depth_px == f32::INFINITY {
                px.copy_from_slice(&backdrop.map(to_u8));
                continue;
            }
            let (l, r) = (u.saturating_sub(1), (u + 1).min(w - 1));
            // The printed sheet: the squares inside a white margin. Far from it (the common
            // case) only the table's texture is needed.
            let reach = margin + SHEET_GUARD_MM;
            let near_sheet =
                bx > x0 - reach && bx < x1 + reach && by > y0 - reach && by < y1 + reach;
            let table_colour = || {
                let shade =
                    1.0 + TEXTURE_STRENGTH * f32::from(table_texture(tile, bx, by)) * (1.0 / 127.0);
                table.map(|c| c * shade)
            };
            if !near_sheet {
                // Plain table: its lit colour per texture level was made once per frame.
                let level = usize::from(table_texture(tile, bx, by) as u8);
                px.copy_from_slice(wood_bgr.get(level).unwrap_or(&wood_bgr[0]));
                continue;
            }
            let colour = {
                // Pixel footprint on the board along board x and y, mm (sharp where unknown).
                let fx =
                    (0.5 * (at(&row_bx, r) - at(&row_bx, l)).abs() + (bx - prev_x).abs()).max(1e-3);
                let fy =
                    (0.5 * (at(&row_by, r) - at(&row_by, l)).abs() + (by - prev_y).abs()).max(1e-3);
                // A printed marker (on the paper, clear of the squares: validated).
                if let Some(ink) = markers.dark_share(bx, by, fx, fy) {
                    let c = zip3(dark, light, |d, l| d * ink + l * (1.0 - ink));
                    px.copy_from_slice(&c.map(to_u8));
                    continue;
                }
                let (ifx, ify) = (1.0 / fx, 1.0 / fy);
                let paper = coverage(bx - x0 + margin, x1 + margin - bx, ifx)
                    * coverage(by - y0 + margin, y1 + margin - by, ify);
                let squares = coverage(bx - x0, x1 - bx, ifx) * coverage(by - y0, y1 - by, ify);
                let checker =
                    square_wave(bx * inv_sq, ifx * sq, ix) * square_wave(by * inv_sq, ify * sq, iy);
                let dark_share = squares * 0.5 * (1.0 + checker);
                if paper >= 1.0 && (dark_share == 0.0 || dark_share == 1.0) {
                    // Inside one square or on the bare paper: a colour made once per frame.
                    px.copy_from_slice(if dark_share == 1.0 {
                        &dark_u8
                    } else {
                        &light_u8
                    });
                    continue;
                }
                let sheet = zip3(dark, light, |d, l| d * dark_share + l * (1.0 - dark_share));
                if paper >= 1.0 {
                    sheet
                } else {
                    let base = table_colour();
                    zip3(sheet, base, |s, b| s * paper + b * (1.0 - paper))
                }
            };
            px.copy_from_slice(&colour.map(to_u8));
        }
        std::mem::swap(&mut prev_bx, &mut row_bx);
        std::mem::swap(&mut prev_by, &mut row_by);
    }
}

/// Rounds to the nearest grey level, saturating (`as` saturates; no libm call per pixel).
fn to_u8(v: f32) -> u8 {
    (v + 0.5) as u8
}

/// `floor` as an integer, branch-free and without a libm call (baseline x86-64 has no rounding
/// instruction, and a saturating cast costs several): adding 1.5 * 2^23 rounds to the nearest
/// integer in the mantissa, then one step down where that rounded up. Exact for |x| < 2^22,
/// which covers any table distance (mm) the camera can see.
fn floor_i32(x: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0;
    // The trick holds for |x| < 2^22; far off the table (a camera looking at the horizon
    // mid-move) the exact square does not matter, only that nothing overflows.
    let x = x.clamp(-4_000_000.0, 4_000_000.0);
    let nearest = ((x + MAGIC).to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
    nearest.wrapping_sub(i32::from(nearest as f32 > x))
}

/// Box-filtered +-1 square wave of period two squares (s in squares, `inv_f` the inverse of the
/// pixel footprint in squares): +1 on even squares, ramping linearly across each edge between
/// squares `first..=last`.
fn square_wave(s: f32, inv_f: f32, (first, last): (i64, i64)) -> f32 {
    let raw = i64::from(floor_i32(s));
    let floor = raw as f32;
    let i = raw.clamp(first, last);
    let sign = if i.rem_euclid(2) == 0 { 1.0 } else { -1.0 };
    if raw != i {
        // Beyond the outer squares: the outer square's colour continues, without an edge.
        return sign;
    }
    let frac = s - floor;
    let low = if i > first { frac } else { f32::INFINITY };
    let high = if i < last { 1.0 - frac } else { f32::INFINITY };
    sign * (2.0 * low.min(high) * inv_f).min(1.0)
}

/// Fraction of a pixel (`inv_f` the inverse of its footprint) inside an interval, from the
/// distances to its ends.
fn coverage(to_low: f32, to_high: f32, inv_f: f32) -> f32 {
    (to_low.min(to_high) * inv_f + 0.5).clamp(0.0, 1.0)
}

/// Side of the square texture tile, cells (a power of two; 16 KB of bytes stays in the
/// first-level cache, which a per-pixel hash or a bigger tile does not).
const TILE: usize = 128;

/// The table's wood texture in -127..=127, one cell per `SPECKLE_MM` square, made once: streaks
/// `GRAIN_ALONG_MM` long and one cell wide along board x, plus a fine speckle.
fn wood_tile() -> &'static [i8] {
    static CELLS: std::sync::OnceLock<Vec<i8>> = std::sync::OnceLock::new();
    CELLS.get_or_init(|| {
        let noise = |i: usize, j: usize, salt: u64| {
            (mix64((j * TILE + i) as u64 ^ salt) >> 40) as f32 * (2.0 / (1u64 << 24) as f32) - 1.0
        };
        let streak = (GRAIN_ALONG_MM / SPECKLE_MM).round().max(1.0) as usize;
        (0..TILE * TILE)
            .map(|k| {
                let (i, j) = (k % TILE, k / TILE);
                let v = 0.7 * noise(i / streak, j, 11) + 0.3 * noise(i, j, 23);
                (v * 127.0).round() as i8
            })
            .collect()
    })
}

/// The texture level at board point (x, y) mm, -127..=127.
fn table_texture(tile: &[i8], bx: f32, by: f32) -> i8 {
    let i = (floor_i32(bx * (1.0 / SPECKLE_MM)) as usize) & (TILE - 1);
    let j = (floor_i32(by * (1.0 / SPECKLE_MM)) as usize) & (TILE - 1);
    tile.get(j * TILE + i).copied().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_floor_matches_floor() {
        for x in [
            -3.5f32, -3.0, -2.999, -0.5, -0.0001, 0.0, 0.3, 0.5, 0.9999, 1.0, 7.5, 1234.56, -4321.9,
        ] {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }

    /// A camera looking at the horizon mid-move: far-off table points must not overflow
    /// (a debug build panicked here and took the camera thread down).
    #[test]
    fn fast_floor_never_overflows() {
        for x in [
            1.0e9f32,
            -1.0e9,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NAN,
        ] {
            let _ = floor_i32(x);
        }
        assert_eq!(floor_i32(3_999_999.0), 3_999_999);
    }
}
