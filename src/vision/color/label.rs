//! The labels of a region of a BGR frame, straight from its pixels: what `label_image` gives on
//! OpenCV's HSV conversion and CLAHE of the region, both redone here bit for bit.
//!
//! Two passes over the rows. The first takes V (for CLAHE's tables, which need every pixel)
//! and the lowest channel. The second keeps the pixels whose S can reach a class (a branchless
//! test over the row) and only for those computes H and S and, through the row's two tile
//! tables, whether the equalised V lies in the window. Most of a board is black, white or
//! grey: H, S and the blend are computed for about one pixel in seven.

use super::ColorTable;
use crate::vision::VisionError;
use crate::vision::clahe::{Clahe, ClaheRow};
use crate::vision::masks::{CELL_PX, Cells};
use crate::vision::parallel::run_all;

/// A region of a BGR frame (3 bytes a pixel): `width` x `height` px from `x`, `y` of an image
/// whose rows are `stride` bytes apart in `data`.
#[derive(Debug, Clone, Copy)]
pub struct BgrRegion<'a> {
    pub data: &'a [u8],
    pub stride: usize,
    pub x: usize,
    pub y: usize,
    pub width: usize,
    pub height: usize,
}

impl BgrRegion<'_> {
    /// Row `y` of the region (empty past the data).
    pub fn row(&self, y: usize) -> &[u8] {
        let start = (self.y + y) * self.stride + self.x * 3;
        self.data.get(start..start + self.width * 3).unwrap_or(&[])
    }
}

/// `label_region`'s buffers, kept between frames.
#[derive(Debug, Default)]
pub struct LabelScratch {
    /// V and the lowest channel of the whole region.
    v: Vec<u8>,
    lo: Vec<u8>,
    bands: Vec<Band>,
}

/// One band of rows' buffers: a row's running maximum and minimum of 3 bytes and whether its
/// pixels' S may reach a class, the band's CLAHE counts and the cells it labelled.
#[derive(Debug, Default)]
struct Band {
    max3: Vec<u8>,
    min3: Vec<u8>,
    maybe: Vec<u8>,
    hist: Vec<u32>,
    cells: Cells,
}

impl LabelScratch {
    /// V and the lowest channel of the region last labelled, row-major over it.
    pub fn values(&self) -> (&[u8], &[u8]) {
        (&self.v, &self.lo)
    }
}

/// V and the lowest channel of every pixel of `region`, row-major over it.
pub fn region_values(region: &BgrRegion<'_>) -> (Vec<u8>, Vec<u8>) {
    let w = region.width;
    let (mut v, mut lo) = (vec![0u8; w * region.height], vec![0u8; w * region.height]);
    let (mut max3, mut min3) = (Vec::new(), Vec::new());
    let rows = v
        .chunks_exact_mut(w.max(1))
        .zip(lo.chunks_exact_mut(w.max(1)));
    for (y, (v, lo)) in rows.enumerate() {
        value_and_low(region.row(y), v, lo, &mut max3, &mut min3);
    }
    (v, lo)
}

/// Pixels passed over at once when none of them may reach a class.
const RUN: usize = 16;

impl ColorTable {
    /// The labels of `region` (`labels` row-major over it) inside `mask` (the region's size;
    /// `None`: everywhere), V equalised by `clahe` over the whole region, and the cells holding
    /// each class (`cells`, reset first). Bands of rows go to `threads` threads.
    #[allow(clippy::too_many_arguments)]
    pub fn label_region(
        &self,
        region: &BgrRegion<'_>,
        mask: Option<&[u8]>,
        clahe: &mut Clahe,
        scratch: &mut LabelScratch,
        labels: &mut Vec<u8>,
        cells: &mut Cells,
        threads: usize,
    ) -> Result<(), VisionError> {
        let (w, h) = (region.width, region.height);
        let classes = self.names.len();
        cells.reset(w, h, classes);
        let LabelScratch { v, lo, bands } = scratch;
        // V and the lowest channel are written whole below; the labels only where labelled.
        v.resize(w * h, 0);
        lo.resize(w * h, 0);
        labels.clear();
        labels.resize(w * h, 0);
        // Bands of whole cells of rows, one a thread.
        let band_h = h
            .div_ceil(threads.max(1))
            .next_multiple_of(CELL_PX)
            .max(CELL_PX);
        let band_px = (band_h * w).max(1);
        bands.resize_with(h.div_ceil(band_h), Band::default);
        clahe.begin(w, h);
        {
            let clahe = &*clahe;
            let jobs = v
                .chunks_mut(band_px)
                .zip(lo.chunks_mut(band_px))
                .zip(bands.iter_mut())
                .enumerate()
                .map(|(i, ((v, lo), band))| {
                    move || {
                        let rows = v
                            .chunks_exact_mut(w.max(1))
                            .zip(lo.chunks_exact_mut(w.max(1)));
                        for (j, (v, lo)) in rows.enumerate() {
                            let y = i * band_h + j;
                            value_and_low(region.row(y), v, lo, &mut band.max3, &mut band.min3);
                        }
                        clahe.count_rows(v, i * band_h, &mut band.hist);
                    }
                })
                .collect();
            run_all(jobs)?;
        }
        clahe.finish(v, bands.iter().map(|b| b.hist.as_slice()));
        {
            let clahe = &*clahe;
            let jobs = labels
                .chunks_mut(band_px)
                .zip(v.chunks(band_px).zip(lo.chunks(band_px)))
                .zip(bands.iter_mut())
                .enumerate()
                .map(|(i, ((out, (v, lo)), band))| {
                    move || {
                        let y0 = i * band_h;
                        band.cells.reset(w, h, classes);
                        let mask = mask.map(|m| m.get(y0 * w..).unwrap_or(&[]));
                        self.label_band(region, mask, clahe, (v, lo), out, y0, band);
                    }
                })
                .collect();
            run_all(jobs)?;
        }
        for band in bands.iter() {
            cells.merge(&band.cells);
        }
        Ok(())
    }

    /// The labels of one band of rows from `y0` (`out`, `v` and `lo` over the band; `mask`
    /// from the band's first row).
    #[allow(clippy::too_many_arguments)]
    fn label_band(
        &self,
        region: &BgrRegion<'_>,
        mask: Option<&[u8]>,
        clahe: &Clahe,
        (v, lo): (&[u8], &[u8]),
        out: &mut [u8],
        y0: usize,
        band: &mut Band,
    ) {
        let w = region.width.max(1);
        // S >= min_s needs diff * 255 >= (min_s - 1) * v at least (OpenCV's rounded 255 / v
        // errs by under 1/16 of a level).
        let floor = u16::from(self.min_s.saturating_sub(1));
        band.maybe.resize(w, 0);
        let rows = v
            .chunks_exact(w)
            .zip(lo.chunks_exact(w))
            .zip(out.chunks_exact_mut(w));
        for (j, ((v, lo), out)) in rows.enumerate() {
            let y = y0 + j;
            let m = mask.map(|m| m.get(j * w..(j + 1) * w).unwrap_or(&[]));
            may_reach(v, lo, m, floor, &mut band.maybe);
            let Some(tables) = clahe.row(y) else { continue };
            let row = Row {
                pixels: region.row(y).as_chunks::<3>().0,
                v,
                lo,
                tables,
            };
            let cells = &mut band.cells;
            self.label_row(&row, &band.maybe, out, |l, x| cells.mark(l, x, y));
        }
    }

    /// The labels of the row's pixels marked in `maybe`.
    fn label_row(
        &self,
        row: &Row<'_>,
        maybe: &[u8],
        out: &mut [u8],
        mut labelled: impl FnMut(u8, usize),
    ) {
        for (run, flags) in maybe.chunks(RUN).enumerate() {
            if flags.iter().fold(0, |a, &f| a | f) == 0 {
                continue;
            }
            for (j, _) in flags.iter().enumerate().filter(|(_, f)| **f != 0) {
                let x = run * RUN + j;
                let label = self.label_at(row, x);
                if label != 0
                    && let Some(slot) = out.get_mut(x)
                {
                    *slot = label;
                    labelled(label, x);
                }
            }
        }
    }

    /// The label of pixel `x` of the row.
    #[inline]
    fn label_at(&self, row: &Row<'_>, x: usize) -> u8 {
        let (Some(&p), Some(&v), Some(&lo)) = (row.pixels.get(x), row.v.get(x), row.lo.get(x))
        else {
            return 0;
        };
        let diff = v - lo;
        let s = self.hsv.saturation(v, diff);
        let h = self.hsv.hue(p, v, diff);
        let t = &row.tables;
        self.label_with(h, s, |a, b| t.within(x, v, a, b), || t.at(x, v))
    }
}

/// One row's pixels, their V and lowest channel, and its CLAHE tables.
struct Row<'a> {
    pixels: &'a [[u8; 3]],
    v: &'a [u8],
    lo: &'a [u8],
    tables: ClaheRow<'a>,
}

/// V and the lowest channel of a row of BGR bytes: the maximum and minimum of every 3
/// consecutive bytes (loops the compiler vectorises), read at each pixel's first byte, 16
/// pixels at a time (fixed offsets, no strided iterator).
fn value_and_low(
    bytes: &[u8],
    v: &mut [u8],
    lo: &mut [u8],
    max3: &mut Vec<u8>,
    min3: &mut Vec<u8>,
) {
    if bytes.len() < 3 * v.len() {
        v.fill(0);
        lo.fill(0);
    }
    let n = bytes.len().saturating_sub(2);
    let (b1, b2) = (bytes.get(1..).unwrap_or(&[]), bytes.get(2..).unwrap_or(&[]));
    // Room for the last block's reads past `n` (their values are never kept: grown only, not
    // cleared, as every byte below `n` is written next).
    for buf in [&mut *max3, &mut *min3] {
        if buf.len() < n + 48 {
            buf.resize(n + 48, 0);
        }
    }
    for (o, ((&a, &b), &c)) in max3.iter_mut().zip(bytes.iter().zip(b1).zip(b2)) {
        *o = a.max(b).max(c);
    }
    for (o, ((&a, &b), &c)) in min3.iter_mut().zip(bytes.iter().zip(b1).zip(b2)) {
        *o = a.min(b).min(c);
    }
    let pixels = v.len().min(n.div_ceil(3));
    let (v, lo) = (
        v.get_mut(..pixels).unwrap_or(&mut []),
        lo.get_mut(..pixels).unwrap_or(&mut []),
    );
    pick_thirds(max3, v);
    pick_thirds(min3, lo);
}

/// `out[i] = src[3 i]`, 16 at a time (`src` at least 48 bytes longer than `3 out.len()` - 48).
fn pick_thirds(src: &[u8], out: &mut [u8]) {
    let (blocks, rest) = out.as_chunks_mut::<16>();
    let (srcs, _) = src.as_chunks::<48>();
    for (o, s) in blocks.iter_mut().zip(srcs) {
        for (i, slot) in o.iter_mut().enumerate() {
            // A constant index into a 48-byte array once unrolled.
            *slot = s.get(3 * i).copied().unwrap_or(0);
        }
    }
    let done = blocks.len() * 16;
    for (i, slot) in rest.iter_mut().enumerate() {
        *slot = src.get(3 * (done + i)).copied().unwrap_or(0);
    }
}

/// 1 where a pixel of the row lies in the mask (`None`: everywhere) and its S may reach
/// `floor + 1` (diff * 255 >= floor * v), else 0; without branches, so vectorised.
fn may_reach(v: &[u8], lo: &[u8], mask: Option<&[u8]>, floor: u16, out: &mut [u8]) {
    out.fill(0);
    let pairs = out.iter_mut().zip(v.iter().zip(lo));
    match mask {
        Some(mask) => {
            for ((f, (&v, &l)), &m) in pairs.zip(mask) {
                *f = u8::from(u16::from(v - l) * 255 >= floor * u16::from(v)) & u8::from(m != 0);
            }
        }
        None => {
            for (f, (&v, &l)) in pairs {
                *f = u8::from(u16::from(v - l) * 255 >= floor * u16::from(v));
            }
        }
    }
}
