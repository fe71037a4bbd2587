//! The class masks' filters and where to run them.
//!
//! On a 0/255 mask OpenCV's median (`medianBlur`, border replicated) is a majority vote over the
//! window, and an opening with a square kernel (`morphologyEx`, its default constant border) a
//! windowed minimum then maximum; these do that directly on byte slices, equal to OpenCV's
//! (tests compare). The boxes they run in: around each class's labelled pixels, so that
//! filtering a box gives what filtering the whole region would there.

use super::VisionError;
use opencv::core::{Mat, Point, Rect, Vector};

/// Side of the coarse cells the boxes are found on, px.
pub const CELL_PX: usize = 4;

/// Per class, the coarse cells (`CELL_PX` square) holding at least one of its labels: one
/// `cols` x `rows` byte image per class, 255 where occupied.
#[derive(Debug, Default)]
pub struct Cells {
    pub cols: usize,
    pub rows: usize,
    classes: Vec<Vec<u8>>,
}

impl Cells {
    /// Empty cells for a `width` x `height` image and `classes` classes.
    pub fn reset(&mut self, width: usize, height: usize, classes: usize) {
        self.cols = width.div_ceil(CELL_PX);
        self.rows = height.div_ceil(CELL_PX);
        self.classes.resize_with(classes, Vec::new);
        for c in &mut self.classes {
            c.clear();
            c.resize(self.cols * self.rows, 0);
        }
    }

    /// Pixel (`x`, `y`) has label `label` (1 + the class).
    #[inline]
    pub fn mark(&mut self, label: u8, x: usize, y: usize) {
        let at = (y / CELL_PX) * self.cols + x / CELL_PX;
        if let Some(slot) = self
            .classes
            .get_mut(usize::from(label).wrapping_sub(1))
            .and_then(|c| c.get_mut(at))
        {
            *slot = 255;
        }
    }

    /// Adds the cells `other` (of the same size) holds.
    pub fn merge(&mut self, other: &Cells) {
        for (mine, theirs) in self.classes.iter_mut().zip(&other.classes) {
            for (a, &b) in mine.iter_mut().zip(theirs) {
                *a |= b;
            }
        }
    }

    /// Class `class`'s cells (empty past the classes).
    pub fn of(&self, class: usize) -> &[u8] {
        self.classes.get(class).map_or(&[], |c| c.as_slice())
    }
}

/// Boxes (in the labels' coordinates, `width` x `height` px) around the connected groups of
/// one class's occupied cells, each grown by `pad` px, overlapping boxes merged. With `pad`
/// beyond the filters' reach every pixel of the class lies in one box with a ring free of it
/// inside and outside the box's edge wider than the filters reach.
pub fn candidate_boxes(
    cells: &[u8],
    (cols, rows): (usize, usize),
    (width, height): (i32, i32),
    pad: i32,
) -> Result<Vec<Rect>, VisionError> {
    let grid = Mat::new_rows_cols_with_data(rows as i32, cols as i32, cells)?;
    let mut contours = Vector::<Vector<Point>>::new();
    opencv::imgproc::find_contours(
        &grid,
        &mut contours,
        opencv::imgproc::RETR_EXTERNAL,
        opencv::imgproc::CHAIN_APPROX_SIMPLE,
        Point::new(0, 0),
    )?;
    let cell = CELL_PX as i32;
    let mut boxes: Vec<Rect> = Vec::new();
    for c in contours.iter() {
        let r = opencv::imgproc::bounding_rect(&c)?;
        let r = Rect::new(r.x * cell, r.y * cell, r.width * cell, r.height * cell);
        boxes.push(grow_within(r, pad, width, height));
    }
    // Merge until no two boxes overlap (a handful of boxes: quadratic is fine).
    let mut merged = true;
    while merged {
        merged = false;
        'outer: for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                if let (Some(&a), Some(&b)) = (boxes.get(i), boxes.get(j))
                    && overlaps(a, b)
                {
                    let x0 = a.x.min(b.x);
                    let y0 = a.y.min(b.y);
                    let x1 = (a.x + a.width).max(b.x + b.width);
                    let y1 = (a.y + a.height).max(b.y + b.height);
                    if let Some(slot) = boxes.get_mut(i) {
                        *slot = Rect::new(x0, y0, x1 - x0, y1 - y0);
                    }
                    boxes.swap_remove(j);
                    merged = true;
                    break 'outer;
                }
            }
        }
    }
    boxes.sort_by_key(|r| (r.y, r.x));
    Ok(boxes)
}

fn grow_within(r: Rect, pad: i32, w: i32, h: i32) -> Rect {
    let (x0, y0) = ((r.x - pad).max(0), (r.y - pad).max(0));
    let (x1, y1) = ((r.x + r.width + pad).min(w), (r.y + r.height + pad).min(h));
    Rect::new(x0, y0, (x1 - x0).max(0), (y1 - y0).max(0))
}

pub fn overlaps(a: Rect, b: Rect) -> bool {
    a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height
}

/// Scratch rows kept between calls.
#[derive(Debug, Default)]
pub struct Filters {
    counts: Vec<u8>,
    padded: Vec<u8>,
    tmp: Vec<u8>,
}

impl Filters {
    /// `medianBlur(src, k)` of a 0/255 `w` x `h` mask (k odd, at most 15): 255 where more than
    /// half of the k x k window, the border replicated, is set.
    pub fn median(&mut self, src: &[u8], (w, h): (usize, usize), k: usize, out: &mut Vec<u8>) {
        out.clear();
        out.resize(w * h, 0);
        let r = k / 2;
        let half = (k * k / 2) as u8;
        let row = |y: usize| src.get(y * w..(y + 1) * w).unwrap_or(&[]);
        for (y, o) in out.chunks_exact_mut(w.max(1)).enumerate().take(h) {
            self.counts.clear();
            self.counts.resize(w, 0);
            for dy in 0..k {
                let yy = (y + dy).saturating_sub(r).min(h - 1);
                for (c, &v) in self.counts.iter_mut().zip(row(yy)) {
                    *c += v & 1;
                }
            }
            // The column counts with the border replicated, then summed along the row as k
            // shifted copies (at most 15 x 15 = 225: bytes hold it).
            self.padded.clear();
            let first = self.counts.first().copied().unwrap_or(0);
            let last = self.counts.last().copied().unwrap_or(0);
            self.padded.extend(std::iter::repeat_n(first, r));
            self.padded.extend_from_slice(&self.counts);
            self.padded.extend(std::iter::repeat_n(last, r));
            self.tmp.clear();
            self.tmp.resize(w, 0);
            for j in 0..k {
                let shifted = self.padded.get(j..j + w).unwrap_or(&[]);
                for (s, &c) in self.tmp.iter_mut().zip(shifted) {
                    *s = s.saturating_add(c);
                }
            }
            for (slot, &sum) in o.iter_mut().zip(&self.tmp) {
                *slot = if sum > half { 255 } else { 0 };
            }
        }
    }

    /// `morphologyEx(src, MORPH_OPEN, k x k rectangle)` of a 0/255 `w` x `h` mask with OpenCV's
    /// default border (outside counts as set for the erosion, as clear for the dilation).
    pub fn open(&mut self, src: &[u8], (w, h): (usize, usize), k: usize, out: &mut Vec<u8>) {
        let mut eroded = std::mem::take(&mut self.tmp);
        window(src, (w, h), k / 2, &mut eroded, &mut self.counts, u8::min);
        window(&eroded, (w, h), k / 2, out, &mut self.counts, u8::max);

        self.tmp = eroded;
    }
}

/// `op` (min or max) over the (2r + 1) square window of every pixel, the window cut at the
/// image's edge (for min on a set border and max on a clear one, what the border gives).
fn window(
    src: &[u8],
    (w, h): (usize, usize),
    r: usize,
    out: &mut Vec<u8>,
    col: &mut Vec<u8>,
    op: impl Fn(u8, u8) -> u8 + Copy,
) {
    out.clear();
    out.resize(w * h, 0);
    let row = |y: usize| src.get(y * w..(y + 1) * w).unwrap_or(&[]);
    for (y, o) in out.chunks_exact_mut(w.max(1)).enumerate().take(h) {
        col.clear();
        col.extend_from_slice(row(y));
        for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
            for (c, &v) in col.iter_mut().zip(row(yy)) {
                *c = op(*c, v);
            }
        }
        for (a, &b) in o.iter_mut().zip(col.iter()) {
            *a = b;
        }
        for d in 1..=r.min(w.saturating_sub(1)) {
            let (head, tail) = (col.get(..w - d).unwrap_or(&[]), col.get(d..).unwrap_or(&[]));
            for (a, &b) in o.iter_mut().zip(tail) {
                *a = op(*a, b);
            }
            for (a, &b) in o.get_mut(d..).unwrap_or(&mut []).iter_mut().zip(head) {
                *a = op(*a, b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::Size;
    use opencv::prelude::*;

    fn mat(src: &[u8], w: usize, h: usize) -> Mat {
        Mat::new_rows_cols_with_data(h as i32, w as i32, src)
            .unwrap()
            .try_clone()
            .unwrap()
    }

    #[test]
    fn median_and_opening_match_opencv_on_binary_masks() {
        let mut seed = 99u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        let mut f = Filters::default();
        let (mut ours, mut opened) = (Vec::new(), Vec::new());
        for &(w, h) in &[(1usize, 1usize), (3, 2), (7, 5), (40, 31), (133, 120)] {
            for density in [10u32, 45, 55, 90] {
                // Blobs and speckle: squares of random size over noise.
                let mut src: Vec<u8> = (0..w * h)
                    .map(|_| if next() % 100 < density / 3 { 255 } else { 0 })
                    .collect();
                for _ in 0..4 {
                    let (x0, y0, s) = (next() as usize % w, next() as usize % h, next() % 15);
                    for y in y0..(y0 + s as usize).min(h) {
                        for x in x0..(x0 + s as usize).min(w) {
                            src[y * w + x] = if density > 50 { 255 } else { 0 };
                        }
                    }
                }
                let m = mat(&src, w, h);
                for k in [1usize, 3, 5, 7, 15] {
                    let mut theirs = Mat::default();
                    opencv::imgproc::median_blur(&m, &mut theirs, k as i32).unwrap();
                    f.median(&src, (w, h), k, &mut ours);
                    assert_eq!(ours, theirs.data_bytes().unwrap(), "median {k} on {w}x{h}");

                    let kernel = opencv::imgproc::get_structuring_element(
                        opencv::imgproc::MORPH_RECT,
                        Size::new(k as i32, k as i32),
                        Point::new(-1, -1),
                    )
                    .unwrap();
                    let mut theirs = Mat::default();
                    opencv::imgproc::morphology_ex(
                        &m,
                        &mut theirs,
                        opencv::imgproc::MORPH_OPEN,
                        &kernel,
                        Point::new(-1, -1),
                        1,
                        opencv::core::BORDER_CONSTANT,
                        opencv::imgproc::morphology_default_border_value().unwrap(),
                    )
                    .unwrap();
                    f.open(&src, (w, h), k, &mut opened);
                    assert_eq!(opened, theirs.data_bytes().unwrap(), "open {k} on {w}x{h}");
                }
            }
        }
    }

    #[test]
    fn candidate_boxes_cover_every_pixel_of_a_class_with_a_free_ring_and_never_overlap() {
        let (w, h) = (200usize, 120usize);
        let mut cells = Cells::default();
        cells.reset(w, h, 2);
        let mut labels = vec![0u8; w * h];
        // Class 1: two blobs close enough to merge and one far off; class 2: one blob.
        for (x0, y0, l) in [(20, 20, 1u8), (36, 24, 1), (150, 80, 1), (100, 30, 2)] {
            for y in y0..y0 + 12 {
                for x in x0..x0 + 12 {
                    labels[y * w + x] = l;
                    cells.mark(l, x, y);
                }
            }
        }
        let reach = 6;
        let dims = (cells.cols, cells.rows);
        let boxes = candidate_boxes(cells.of(0), dims, (w as i32, h as i32), reach).unwrap();
        assert_eq!(boxes.len(), 2, "{boxes:?}");
        for (i, a) in boxes.iter().enumerate() {
            for b in boxes.iter().skip(i + 1) {
                assert!(!overlaps(*a, *b), "{a:?} {b:?}");
            }
        }
        for y in 0..h as i32 {
            for x in 0..w as i32 {
                if labels[y as usize * w + x as usize] != 1 {
                    continue;
                }
                // Inside a box, and at least `reach` from its edge unless the image ends there.
                assert!(boxes.iter().any(|b| {
                    x - b.x >= reach
                        && y - b.y >= reach
                        && b.x + b.width - 1 - x >= reach
                        && b.y + b.height - 1 - y >= reach
                }));
            }
        }
        // Class 2's blob is in none of class 1's boxes' business: its own box only.
        let other = candidate_boxes(cells.of(1), dims, (w as i32, h as i32), reach).unwrap();
        assert_eq!(other.len(), 1);
    }
}
