//! CLAHE on an 8-bit image exactly as OpenCV 4.6's `cv::CLAHE` computes it (tests compare bit
//! for bit), split in two: the tiles' look-up tables from the whole image, then the equalised
//! value of any one pixel. The detection needs the equalised V only where a pixel's hue and
//! saturation can make a colour class, a small part of the board.
//!
//! As in OpenCV: an image whose sides are not both multiples of the tile counts is extended
//! (reflect-101) by `tiles - side % tiles` on the right and bottom for the tables, even a side
//! that is a multiple; the tables clip each tile's histogram at `clip * tile area / 256` and
//! spread the excess; a pixel blends the four nearest tiles' tables in single precision.

/// Reflect-101 index into `0..len` (OpenCV's `borderInterpolate`).
fn reflect101(mut p: i64, len: i64) -> usize {
    if len <= 1 {
        return 0;
    }
    while p < 0 || p >= len {
        p = if p < 0 { -p } else { 2 * len - p - 2 };
    }
    p as usize
}

/// `x` rounded to the nearest integer, ties to even, as OpenCV's `cvRound` (for |x| < 2^22:
/// adding 1.5 * 2^23 leaves no fraction bits, so the FPU rounds; `round_ties_even` is a libm
/// call on baseline x86-64).
#[inline]
fn round_even(x: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0;
    (x + MAGIC) - MAGIC
}

/// One axis' blend: the two tiles (their table offsets) and their weights.
#[derive(Debug, Clone, Copy, Default)]
struct Blend {
    near: u32,
    far: u32,
    w_near: f32,
    w_far: f32,
}

/// The per-pixel blend weights along one side of `len` px in tiles of `tile` px.
fn blends(len: usize, tile: usize, tiles: usize, stride: u32, out: &mut Vec<Blend>) {
    out.clear();
    let inv = 1.0f32 / tile as f32;
    let last = tiles.saturating_sub(1) as i64;
    for i in 0..len {
        let f = i as f32 * inv - 0.5;
        let t1 = f.floor();
        let w_far = f - t1;
        let t1 = t1 as i64;
        out.push(Blend {
            near: t1.clamp(0, last) as u32 * stride,
            far: (t1 + 1).min(last).max(0) as u32 * stride,
            w_near: 1.0 - w_far,
            w_far,
        });
    }
}

/// The image's size, its extension's height and the tiles' size, px.
#[derive(Debug, Clone, Copy, Default)]
struct Size {
    width: usize,
    height: usize,
    ext_h: usize,
    tile_w: usize,
    tile_h: usize,
}

/// The tables of one image and what blends them; buffers kept from image to image.
#[derive(Debug, Clone)]
pub struct Clahe {
    tiles_x: usize,
    tiles_y: usize,
    clip_limit: f64,
    size: Size,
    /// Per tile (row-major), 256 entries.
    luts: Vec<u8>,
    hist: Vec<u32>,
    cols: Vec<Blend>,
    rows: Vec<Blend>,
}

impl Clahe {
    /// `tiles` per side (at least 1), OpenCV's clip limit (0 or less: no clipping).
    pub fn new(tiles: usize, clip_limit: f64) -> Self {
        let tiles = tiles.max(1);
        Clahe {
            tiles_x: tiles,
            tiles_y: tiles,
            clip_limit,
            size: Size::default(),
            luts: Vec::new(),
            hist: Vec::new(),
            cols: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// The tables of `src` (`width` x `height`, row-major; rows past its end are left out).
    pub fn prepare(&mut self, src: &[u8], width: usize, height: usize) {
        let mut hist = Vec::new();
        self.begin(width, height);
        self.count_rows(src, 0, &mut hist);
        self.finish(src, [hist.as_slice()]);
    }

    /// Sets up the tables of a `width` x `height` image: then `count_rows` (for any bands of
    /// rows, in any order, on any thread) and `finish`.
    pub fn begin(&mut self, width: usize, height: usize) {
        let (tx, ty) = (self.tiles_x, self.tiles_y);
        let (ext_w, ext_h) = if width.is_multiple_of(tx) && height.is_multiple_of(ty) {
            (width, height)
        } else {
            (width + tx - width % tx, height + ty - height % ty)
        };
        self.size = Size {
            width,
            height,
            ext_h,
            tile_w: (ext_w / tx).max(1),
            tile_h: (ext_h / ty).max(1),
        };
        let z = self.size;
        blends(width, z.tile_w, tx, 256, &mut self.cols);
        blends(height, z.tile_h, ty, (tx * 256) as u32, &mut self.rows);
    }

    /// Counts the rows `band` holds (`band.len() / width` rows of the image from `y0`) into
    /// `hist` (cleared first): the tiles' histograms of those rows of the extended image.
    pub fn count_rows(&self, band: &[u8], y0: usize, hist: &mut Vec<u32>) {
        let z = self.size;
        hist.clear();
        hist.resize(self.tiles_x * self.tiles_y * 256, 0);
        for (i, row) in band.chunks_exact(z.width.max(1)).enumerate() {
            self.count_row(row, y0 + i, hist);
        }
    }

    /// Row `r` of the extended image, which reads `row` of the image, into `hist`.
    fn count_row(&self, row: &[u8], r: usize, hist: &mut [u32]) {
        let (tx, z) = (self.tiles_x, self.size);
        let tile_row = (r / z.tile_h).min(self.tiles_y - 1) * tx;
        for t in 0..tx {
            let Some(h) = hist.get_mut((tile_row + t) * 256..(tile_row + t + 1) * 256) else {
                continue;
            };
            let (c0, c1) = (t * z.tile_w, (t + 1) * z.tile_w);
            let span = row.get(c0.min(row.len())..c1.min(row.len())).unwrap_or(&[]);
            for &v in span {
                if let Some(n) = h.get_mut(usize::from(v)) {
                    *n += 1;
                }
            }
            // The extension's columns of this tile read the row mirrored.
            for c in c1.min(c0.max(z.width))..c1 {
                let v = row.get(reflect101(c as i64, z.width as i64)).copied();
                if let Some(n) = h.get_mut(usize::from(v.unwrap_or(0))) {
                    *n += 1;
                }
            }
        }
    }

    /// The tables from the counted bands (`parts`, covering every row of `src` once) and the
    /// extension's rows below the image, which mirror `src`.
    pub fn finish<'a>(&mut self, src: &[u8], parts: impl IntoIterator<Item = &'a [u32]>) {
        let (tx, ty, z) = (self.tiles_x, self.tiles_y, self.size);
        let mut hist = std::mem::take(&mut self.hist);
        hist.clear();
        hist.resize(tx * ty * 256, 0);
        for part in parts {
            for (n, &p) in hist.iter_mut().zip(part) {
                *n += p;
            }
        }
        for r in z.height..z.ext_h {
            let y = reflect101(r as i64, z.height as i64);
            let row = src.get(y * z.width..(y + 1) * z.width).unwrap_or(&[]);
            self.count_row(row, r, &mut hist);
        }
        self.hist = hist;
        let (tw, th) = (z.tile_w, z.tile_h);
        let area = tw * th;
        let clip = if self.clip_limit > 0.0 {
            ((self.clip_limit * area as f64 / 256.0) as u32).max(1)
        } else {
            0
        };
        let scale = 255.0f32 / area as f32;
        self.luts.clear();
        self.luts.resize(tx * ty * 256, 0);
        for (hist, lut) in self
            .hist
            .chunks_exact_mut(256)
            .zip(self.luts.chunks_exact_mut(256))
        {
            if clip > 0 {
                let mut clipped = 0u32;
                for n in hist.iter_mut() {
                    if *n > clip {
                        clipped += *n - clip;
                        *n = clip;
                    }
                }
                let batch = clipped / 256;
                let mut residual = clipped - batch * 256;
                for n in hist.iter_mut() {
                    *n += batch;
                }
                if residual != 0 {
                    let step = (256 / residual as usize).max(1);
                    for n in hist.iter_mut().step_by(step) {
                        if residual == 0 {
                            break;
                        }
                        *n += 1;
                        residual -= 1;
                    }
                }
            }
            let mut sum = 0u32;
            for (n, l) in hist.iter().zip(lut.iter_mut()) {
                sum += n;
                *l = round_even(sum as f32 * scale).clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// Row `y`'s view of the tables (`None` outside the prepared image).
    #[inline]
    pub fn row(&self, y: usize) -> Option<ClaheRow<'_>> {
        let r = *self.rows.get(y)?;
        let span = self.tiles_x * 256;
        let table = |at: u32| self.luts.get(at as usize..at as usize + span);
        Some(ClaheRow {
            near: table(r.near)?,
            far: table(r.far)?,
            weights: r,
            cols: &self.cols,
        })
    }

    /// The equalised value of the pixel at (`x`, `y`) whose value is `v` (0 outside the
    /// prepared image).
    #[inline]
    pub fn at(&self, x: usize, y: usize, v: u8) -> u8 {
        self.row(y).map_or(0, |r| r.at(x, v))
    }

    /// The whole image equalised (`out` as long as `src`): what `cv::CLAHE::apply` gives.
    pub fn apply(&mut self, src: &[u8], width: usize, height: usize, out: &mut [u8]) {
        self.prepare(src, width, height);
        for (i, (o, &v)) in out.iter_mut().zip(src).enumerate() {
            *o = self.at(i % width.max(1), i / width.max(1), v);
        }
    }
}

/// The tables one row of pixels blends: the two tile rows nearest it and their weights.
#[derive(Debug, Clone, Copy)]
pub struct ClaheRow<'a> {
    near: &'a [u8],
    far: &'a [u8],
    weights: Blend,
    cols: &'a [Blend],
}

impl ClaheRow<'_> {
    /// The four tables' values that pixel `x` of the row with value `v` blends, and its
    /// column's weights.
    #[inline]
    fn corners(&self, x: usize, v: u8) -> Option<([u8; 4], Blend)> {
        let c = *self.cols.get(x)?;
        let v = usize::from(v);
        let (a, b) = (c.near as usize + v, c.far as usize + v);
        Some((
            [
                *self.near.get(a)?,
                *self.near.get(b)?,
                *self.far.get(a)?,
                *self.far.get(b)?,
            ],
            c,
        ))
    }

    /// OpenCV's blend, in its order of operations.
    #[inline]
    fn blend(&self, [a, b, c, d]: [u8; 4], col: Blend) -> u8 {
        let row = self.weights;
        let near = f32::from(a) * col.w_near + f32::from(b) * col.w_far;
        let far = f32::from(c) * col.w_near + f32::from(d) * col.w_far;
        round_even(near * row.w_near + far * row.w_far).clamp(0.0, 255.0) as u8
    }

    /// The equalised value of pixel `x` of the row whose value is `v` (0 past the row).
    #[inline]
    pub fn at(&self, x: usize, v: u8) -> u8 {
        self.corners(x, v).map_or(0, |(l, c)| self.blend(l, c))
    }

    /// Whether `at(x, v)` lies in `lo..=hi`. The blend stays within its four values (its
    /// weights sum to 1 but for a rounding far below half a level), so only a pixel whose four
    /// values straddle a bound needs the blend itself.
    #[inline]
    pub fn within(&self, x: usize, v: u8, lo: u8, hi: u8) -> bool {
        let Some((l, c)) = self.corners(x, v) else {
            return lo == 0;
        };
        let (min, max) = (
            l[0].min(l[1]).min(l[2]).min(l[3]),
            l[0].max(l[1]).max(l[2]).max(l[3]),
        );
        if min >= lo && max <= hi {
            true
        } else if max < lo || min > hi {
            false
        } else {
            (lo..=hi).contains(&self.blend(l, c))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Mat, Size};
    use opencv::prelude::*;

    fn opencv_clahe(src: &[u8], w: usize, h: usize, tiles: i32, clip: f64) -> Vec<u8> {
        let m = Mat::new_rows_cols_with_data(h as i32, w as i32, src).unwrap();
        let mut c = opencv::imgproc::create_clahe(clip, Size::new(tiles, tiles)).unwrap();
        let mut out = Mat::default();
        c.apply(&m, &mut out).unwrap();
        out.data_bytes().unwrap().to_vec()
    }

    #[test]
    fn matches_opencv_bit_for_bit_on_every_size_rule() {
        // Both sides multiples of the tiles, one of them, neither; small and large clips.
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        for &(w, h, tiles, clip) in &[
            (64usize, 48usize, 8i32, 2.0f64),
            (774, 541, 8, 2.0),
            (776, 541, 8, 2.0),
            (771, 544, 8, 2.0),
            (100, 37, 3, 40.0),
            (31, 17, 4, 0.0),
            (9, 9, 8, 1.0),
        ] {
            // Smooth gradients with noise and flat patches: clipped and unclipped bins.
            let src: Vec<u8> = (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    if (x / 7 + y / 5) % 4 == 0 {
                        200
                    } else {
                        ((x * 3 + y * 2) % 256) as u8 ^ (next() % 16) as u8
                    }
                })
                .collect();
            let mut ours = vec![0u8; w * h];
            Clahe::new(tiles as usize, clip).apply(&src, w, h, &mut ours);
            let theirs = opencv_clahe(&src, w, h, tiles, clip);
            let diff = ours.iter().zip(&theirs).filter(|(a, b)| a != b).count();
            assert_eq!(
                diff, 0,
                "{w}x{h} tiles {tiles} clip {clip}: {diff} pixels differ"
            );
        }
    }
}
