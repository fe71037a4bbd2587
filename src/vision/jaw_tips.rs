//! The open jaws' fingers in the visual servo's look: where they truly appear against where the
//! camera mount puts them. The fingers ride on the camera's wrist, so the difference is the
//! bracket's error (a bent bracket turns the camera), whatever the arm's joints do: the look
//! measures the cube relative to the jaws it sees, not to the mount's idea of them.
//!
//! Both fingers' expected outlines (dark plastic) are slid together over the frame's dark
//! pixels (`[sort.servo] jaw_max_value`) within `jaw_search_px`; the shift that best fills the
//! outlines with dark pixels while leaving a ring around them bright is where they are.

use super::VisionError;
use super::jaw_view::{Finger, Outline, bounds};
use opencv::core::{Mat, Point, Scalar, Vector};
use opencv::prelude::*;

/// Width of the ring around the fingers that should not be dark, px.
const RING_PX: i32 = 6;
/// The ring's part this close to a tip (the cap beyond it, which alone says how far along
/// its length a finger reaches) counts as much as the rest of the ring, px.
const CAP_PX: f64 = 30.0;
/// The fingers are found when at least this share of their outlines is dark (found where they
/// truly are, 95 % and more; the dark squares that mislead the search fill them less) ...
const MIN_INSIDE_DARK: f64 = 0.93;
/// ... and the ring around them is darker by at most this share less (the contrast), ratio.
const MIN_CONTRAST: f64 = 0.35;
/// A finger pixel of the template counts for the shift when the dark share inside exceeds
/// this (the fingers themselves are 93-100 % dark; outlines half on the board's squares and
/// half on paper score below it however many of their pixels are in view) ...
const INSIDE_PIVOT: f64 = 0.85;
/// ... and a ring pixel when the ring's dark share stays below this.
const RING_PIVOT: f64 = 0.5;
/// Fewer visible finger pixels than this and the look does not search for them, px.
const MIN_FINGER_PX: f64 = 300.0;
/// The coarse search's step, px (then every pixel around its best).
const COARSE_PX: i32 = 3;

/// Where the fingers were found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TipShift {
    /// The image shift of both fingers from where the mount puts them, px.
    pub shift_px: [f64; 2],
    /// The share of their outlines dark at that shift, and of the ring around them.
    pub inside_dark: f64,
    pub ring_dark: f64,
}

/// The template's pixels (frame coordinates at the mount's place): inside the fingers, the
/// ring around them and the caps beyond their tips.
struct Template {
    inside: Vec<(i32, i32)>,
    ring: Vec<(i32, i32)>,
    cap: Vec<(i32, i32)>,
}

/// The dark pixels of a frame: 1 dark, 0 not.
struct Dark {
    w: i32,
    h: i32,
    px: Vec<u8>,
}

impl Dark {
    fn new(bgr: &Mat, max_value: f64) -> Result<Dark, VisionError> {
        let bytes = bgr.data_bytes()?;
        let px = bytes
            .chunks_exact(3)
            .map(|p| {
                let v = p.iter().copied().max().unwrap_or(255);
                u8::from(f64::from(v) <= max_value)
            })
            .collect();
        Ok(Dark {
            w: bgr.cols(),
            h: bgr.rows(),
            px,
        })
    }

    /// The share of `pixels` moved by (dx, dy) that are dark, every `stride`-th one, among
    /// those inside the frame, and how many are inside; `None` when none is.
    fn share(&self, pixels: &[(i32, i32)], dx: i32, dy: i32, stride: usize) -> Option<(f64, f64)> {
        let (mut n, mut dark) = (0u32, 0u32);
        for &(x, y) in pixels.iter().step_by(stride.max(1)) {
            let (fx, fy) = (x + dx, y + dy);
            if fx < 0 || fy < 0 || fx >= self.w || fy >= self.h {
                continue;
            }
            n += 1;
            dark += u32::from(
                self.px
                    .get((fy * self.w + fx) as usize)
                    .copied()
                    .unwrap_or(0),
            );
        }
        (n > 0).then(|| {
            (
                f64::from(dark) / f64::from(n),
                f64::from(n) * stride.max(1) as f64,
            )
        })
    }
}

/// The fingers' score at a shift, a matched filter over the pixels in the frame: each pixel
/// inside the outlines counts by how far the dark share there exceeds [`INSIDE_PIVOT`]
/// (twice: a finger is dark all over, while the board's dark squares around it may darken
/// the ring), each pixel of the ring around them by how far its dark share stays below
/// [`RING_PIVOT`] (the caps beyond the tips weigh as much as the rest of the ring). Pixels
/// beyond the frame count nothing, so a shift that explains more of the fingers' dark pixels
/// wins over one that pushes most of the outlines out of the frame, where a sliver of them
/// lands on anything dark: with the fingers at the frame's edge only the part in view says
/// where they are. Returns the score and the dark shares inside and in the ring; a shift that
/// leaves fewer than [`MIN_FINGER_PX`] of them in the frame scores nothing.
fn score(t: &Template, d: &Dark, dx: i32, dy: i32, stride: usize) -> Option<(f64, f64, f64)> {
    let (inside, n) = d.share(&t.inside, dx, dy, stride)?;
    if n < MIN_FINGER_PX {
        return None;
    }
    let (ring, n_ring) = d.share(&t.ring, dx, dy, stride).unwrap_or((0.0, 0.0));
    let (cap, n_cap) = d.share(&t.cap, dx, dy, 1).unwrap_or((ring, 0.0));
    let matched = 2.0 * n * (inside - INSIDE_PIVOT)
        + n_ring * (RING_PIVOT - ring)
        + n_ring.max(n_cap) * (RING_PIVOT - cap);
    Some((matched, inside, ring))
}

fn template(fingers: &[Finger], w: i32, h: i32, search_px: f64) -> Result<Template, VisionError> {
    // The outlines cut to the frame grown by the search (a finger's root is huge and near).
    let g = search_px + f64::from(RING_PX);
    let grown = vec![
        [-g, -g],
        [f64::from(w) + g, -g],
        [f64::from(w) + g, f64::from(h) + g],
        [-g, f64::from(h) + g],
    ];
    let outlines: Vec<Outline> = fingers
        .iter()
        .filter_map(|(_, o)| o.as_ref())
        .map(|o| super::visible_area::clip(o, &grown))
        .filter(|o| o.len() >= 3)
        .collect();
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for f in &outlines {
        let (a, b, c, d) = bounds(f);
        (x0, y0, x1, y1) = (x0.min(a), y0.min(b), x1.max(c), y1.max(d));
    }
    let mut t = Template {
        inside: Vec::new(),
        ring: Vec::new(),
        cap: Vec::new(),
    };
    if outlines.is_empty() {
        return Ok(t);
    }
    let (tx, ty) = (x0.floor() as i32 - RING_PX, y0.floor() as i32 - RING_PX);
    let (tw, th) = (
        x1.ceil() as i32 + RING_PX - tx + 1,
        y1.ceil() as i32 + RING_PX - ty + 1,
    );
    let mut inside = Mat::zeros(th, tw, opencv::core::CV_8UC1)?.to_mat()?;
    for f in &outlines {
        let points: Vector<Point> = f
            .iter()
            .map(|p| {
                Point::new(
                    (p[0] - f64::from(tx)).round() as i32,
                    (p[1] - f64::from(ty)).round() as i32,
                )
            })
            .collect();
        opencv::imgproc::fill_convex_poly_def(&mut inside, &points, Scalar::all(255.0))?;
    }
    let mut grown_mask = Mat::default();
    let kernel = opencv::imgproc::get_structuring_element_def(
        opencv::imgproc::MORPH_ELLIPSE,
        opencv::core::Size::new(2 * RING_PX + 1, 2 * RING_PX + 1),
    )?;
    opencv::imgproc::dilate_def(&inside, &mut grown_mask, &kernel)?;
    let tips: Vec<[f64; 2]> = fingers.iter().filter_map(|(tip, _)| *tip).collect();
    let (ib, gb) = (inside.data_bytes()?, grown_mask.data_bytes()?);
    for y in 0..th {
        for x in 0..tw {
            let i = (y * tw + x) as usize;
            let p = (x + tx, y + ty);
            if ib.get(i).is_some_and(|&a| a > 0) {
                t.inside.push(p);
            } else if gb.get(i).is_some_and(|&a| a > 0) {
                let near_tip = tips
                    .iter()
                    .any(|tp| (f64::from(p.0) - tp[0]).hypot(f64::from(p.1) - tp[1]) < CAP_PX);
                if near_tip {
                    t.cap.push(p);
                } else {
                    t.ring.push(p);
                }
            }
        }
    }
    Ok(t)
}

/// The shift of the open `fingers` (their expected tips and outlines, image px) in the BGR
/// frame `bgr`, within `search_px`; the reason instead when too little of them is in view or
/// no shift makes them stand out dark against their surroundings.
pub fn find(
    bgr: &Mat,
    fingers: &[Finger],
    search_px: f64,
    max_value: f64,
) -> Result<Result<TipShift, String>, VisionError> {
    let (w, h) = (bgr.cols(), bgr.rows());
    let t = template(fingers, w, h, search_px)?;
    let d = Dark::new(bgr, max_value)?;
    let seen = t
        .inside
        .iter()
        .filter(|&&(x, y)| x >= 0 && y >= 0 && x < w && y < h)
        .count() as f64;
    if seen < MIN_FINGER_PX || search_px < 1.0 {
        return Ok(Err(format!(
            "the jaw fingers are hardly in view ({seen:.0} px)"
        )));
    }
    let s = search_px.ceil() as i32;
    let mut best: Option<(f64, i32, i32)> = None;
    let consider = |dx: i32, dy: i32, stride: usize, best: &mut Option<(f64, i32, i32)>| {
        if dx * dx + dy * dy > s * s {
            return;
        }
        if let Some((v, _, _)) = score(&t, &d, dx, dy, stride) {
            let better = best.is_none_or(|(b, bx, by)| {
                v > b + 1e-9 || ((v - b).abs() <= 1e-9 && dx * dx + dy * dy < bx * bx + by * by)
            });
            if better {
                *best = Some((v, dx, dy));
            }
        }
    };
    for dy in (-s..=s).step_by(COARSE_PX as usize) {
        for dx in (-s..=s).step_by(COARSE_PX as usize) {
            consider(dx, dy, 2, &mut best);
        }
    }
    let Some((_, cx, cy)) = best else {
        return Ok(Err("the jaw fingers are out of view".into()));
    };
    best = None;
    for dy in cy - COARSE_PX..=cy + COARSE_PX {
        for dx in cx - COARSE_PX..=cx + COARSE_PX {
            consider(dx, dy, 1, &mut best);
        }
    }
    let Some((_, bx, by)) = best else {
        return Ok(Err("the jaw fingers are out of view".into()));
    };
    let (_, inside_dark, ring_dark) = score(&t, &d, bx, by, 1).unwrap_or((0.0, 0.0, 1.0));
    let found = TipShift {
        shift_px: [f64::from(bx), f64::from(by)],
        inside_dark,
        ring_dark,
    };
    if inside_dark < MIN_INSIDE_DARK || inside_dark - ring_dark < MIN_CONTRAST {
        return Ok(Err(format!(
            "the jaw fingers do not stand out (best at ({:+.0}, {:+.0}) px: {:.0} % dark, \
             {:.0} % around)",
            found.shift_px[0],
            found.shift_px[1],
            100.0 * inside_dark,
            100.0 * ring_dark
        )));
    }
    Ok(Ok(found))
}
