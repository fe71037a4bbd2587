//! Colour classes: every pixel of one HSV image (V equalised) goes to at most one class, the
//! first whose window holds it; red's two windows wrap around H = 0/179.
//!
//! [`ColorTable::label_region`] labels a region of a BGR frame straight away: OpenCV's own HSV
//! conversion and CLAHE redone here bit for bit (tests compare), H and S only where a class
//! is still possible, the equalised V only where H and S make one.

use crate::config::{ColorClass, HsvRange};
use std::collections::BTreeMap;

mod label;

pub use label::{BgrRegion, LabelScratch, region_values};

/// OpenCV's fixed point for the HSV conversion of 8-bit images, bits.
const HSV_SHIFT: u32 = 12;

/// OpenCV's 8-bit BGR to HSV conversion (`COLOR_BGR2HSV`, H in 0..180), integer for integer.
#[derive(Debug, Clone)]
pub struct Hsv {
    /// 255 / v and 180 / (6 diff), fixed point, as OpenCV rounds them.
    sdiv: [i32; 256],
    hdiv: [i32; 256],
}

impl Default for Hsv {
    fn default() -> Self {
        let mut sdiv = [0i32; 256];
        let mut hdiv = [0i32; 256];
        for (i, (s, h)) in sdiv.iter_mut().zip(hdiv.iter_mut()).enumerate().skip(1) {
            *s = (f64::from(255u32 << HSV_SHIFT) / i as f64).round_ties_even() as i32;
            *h = (f64::from(180u32 << HSV_SHIFT) / (6.0 * i as f64)).round_ties_even() as i32;
        }
        Hsv { sdiv, hdiv }
    }
}

impl Hsv {
    /// S of a pixel whose largest channel is `v` and smallest `v - diff`.
    #[inline]
    pub fn saturation(&self, v: u8, diff: u8) -> u8 {
        let sdiv = self.sdiv.get(usize::from(v)).copied().unwrap_or(0);
        ((i32::from(diff) * sdiv + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT) as u8
    }

    /// H of a pixel, `v` and `diff` as for `saturation`.
    #[inline]
    pub fn hue(&self, [b, g, r]: [u8; 3], v: u8, diff: u8) -> u8 {
        let (b, g, r, d) = (i32::from(b), i32::from(g), i32::from(r), i32::from(diff));
        let h = if i32::from(v) == r {
            g - b
        } else if i32::from(v) == g {
            b - r + 2 * d
        } else {
            r - g + 4 * d
        };
        let hdiv = self.hdiv.get(usize::from(diff)).copied().unwrap_or(0);
        let h = (h * hdiv + (1 << (HSV_SHIFT - 1))) >> HSV_SHIFT;
        (if h < 0 { h + 180 } else { h }).clamp(0, 255) as u8
    }

    /// H, S and V of one BGR pixel.
    #[inline]
    pub fn convert(&self, bgr: [u8; 3]) -> [u8; 3] {
        let [b, g, r] = bgr;
        let v = b.max(g).max(r);
        let diff = v - b.min(g).min(r);
        [self.hue(bgr, v, diff), self.saturation(v, diff), v]
    }
}

/// The class windows, looked up by hue first.
#[derive(Debug, Clone)]
pub struct ColorTable {
    pub names: Vec<String>,
    windows: Vec<(u8, HsvRange)>,
    /// For each hue, the bit set of windows whose hue range holds it.
    by_hue: [u64; 256],
    /// For each hue held by exactly one window: that window's label and S and V ranges, so
    /// the per-pixel test is one table look-up and two range checks.
    single: [HueEntry; 256],
    /// The lowest S of all windows.
    min_s: u8,
    hsv: Hsv,
}

/// One hue's class when a single window holds it (`label` 0: none or several).
#[derive(Debug, Clone, Copy, Default)]
struct HueEntry {
    label: u8,
    s: [u8; 2],
    v: [u8; 2],
}

impl ColorTable {
    /// At most 64 windows in all (the config has a handful).
    pub fn new(colors: &BTreeMap<String, ColorClass>) -> Self {
        let mut names = Vec::new();
        let mut windows = Vec::new();
        for (class, (name, c)) in colors.iter().enumerate() {
            names.push(name.clone());
            for w in &c.hsv {
                windows.push((class as u8, *w));
            }
        }
        windows.truncate(64);
        let mut by_hue = [0u64; 256];
        for (i, (_, w)) in windows.iter().enumerate() {
            for h in w.h[0]..=w.h[1] {
                if let Some(bits) = by_hue.get_mut(usize::from(h)) {
                    *bits |= 1 << i;
                }
            }
        }
        let single = std::array::from_fn(|h| {
            let bits = by_hue.get(h).copied().unwrap_or(0);
            match windows.get(bits.trailing_zeros() as usize) {
                Some((class, w)) if bits.count_ones() == 1 => HueEntry {
                    label: class + 1,
                    s: w.s,
                    v: w.v,
                },
                _ => HueEntry::default(),
            }
        });
        let min_s = windows.iter().map(|(_, w)| w.s[0]).min().unwrap_or(u8::MAX);
        ColorTable {
            names,
            windows,
            by_hue,
            single,
            min_s,
            hsv: Hsv::default(),
        }
    }

    /// The HSV conversion the labels are made with.
    pub fn hsv(&self) -> &Hsv {
        &self.hsv
    }

    /// The windows of class `class` (index into `names`).
    pub fn windows_of(&self, class: usize) -> Vec<HsvRange> {
        self.windows
            .iter()
            .filter(|(c, _)| usize::from(*c) == class)
            .map(|(_, w)| *w)
            .collect()
    }

    /// 1 + the class of an HSV pixel (V already equalised), 0 for none.
    #[inline]
    pub fn label(&self, h: u8, s: u8, v: u8) -> u8 {
        // A u8 always indexes a 256-entry table: the checks compile away.
        let e = self.single.get(usize::from(h)).copied().unwrap_or_default();
        if e.label != 0 {
            let inside = s >= e.s[0] && s <= e.s[1] && v >= e.v[0] && v <= e.v[1];
            return if inside { e.label } else { 0 };
        }
        self.label_overlapping(h, s, v)
    }

    /// `label` with V equalised known through `within(lo, hi)` (V in `lo..=hi`) and, where
    /// that is not enough, `value()`.
    #[inline]
    fn label_with(
        &self,
        h: u8,
        s: u8,
        within: impl Fn(u8, u8) -> bool,
        value: impl Fn() -> u8,
    ) -> u8 {
        let e = self.single.get(usize::from(h)).copied().unwrap_or_default();
        if e.label != 0 {
            let inside = s >= e.s[0] && s <= e.s[1] && within(e.v[0], e.v[1]);
            return if inside { e.label } else { 0 };
        }
        if self.by_hue.get(usize::from(h)).is_none_or(|&b| b == 0) {
            return 0;
        }
        self.label_overlapping(h, s, value())
    }

    /// `label` for a hue that no window or several windows hold.
    fn label_overlapping(&self, h: u8, s: u8, v: u8) -> u8 {
        // A u8 always indexes a 256-entry table: the check compiles away.
        let mut bits = self.by_hue.get(usize::from(h)).copied().unwrap_or(0);
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if let Some((class, w)) = self.windows.get(i)
                && (w.s[0]..=w.s[1]).contains(&s)
                && (w.v[0]..=w.v[1]).contains(&v)
            {
                return class + 1;
            }
        }
        0
    }

    /// Labels of a packed HSV image (3 bytes a pixel) with its V channel replaced by `v_eq`,
    /// only where `mask` is non-zero (all pixels when `mask` is `None`).
    /// Pixels beyond the shortest of the slices get label 0.
    pub fn label_image(&self, hsv: &[u8], v_eq: &[u8], mask: Option<&[u8]>, out: &mut [u8]) {
        let pixels = hsv.chunks_exact(3).zip(v_eq.iter());
        let n = match mask {
            Some(m) => {
                let mut n = 0;
                for ((slot, (p, &v)), &m) in out.iter_mut().zip(pixels).zip(m.iter()) {
                    *slot = match p {
                        &[h, s, _] if m != 0 => self.label(h, s, v),
                        _ => 0,
                    };
                    n += 1;
                }
                n
            }
            None => {
                let mut n = 0;
                for (slot, (p, &v)) in out.iter_mut().zip(pixels) {
                    *slot = match p {
                        &[h, s, _] => self.label(h, s, v),
                        _ => 0,
                    };
                    n += 1;
                }
                n
            }
        };
        for slot in out.iter_mut().skip(n) {
            *slot = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Mat, Rect, Size, Vec3b};
    use opencv::prelude::*;

    #[test]
    fn hsv_matches_opencv_for_every_bgr_value() {
        let mut bgr = vec![0u8; 3 << 24];
        for (i, p) in bgr.chunks_exact_mut(3).enumerate() {
            p.copy_from_slice(&[(i >> 16) as u8, (i >> 8) as u8, i as u8]);
        }
        let m = Mat::new_rows_cols_with_bytes::<Vec3b>(4096, 4096, &bgr).unwrap();
        let mut theirs = Mat::default();
        opencv::imgproc::cvt_color_def(&m, &mut theirs, opencv::imgproc::COLOR_BGR2HSV).unwrap();
        let hsv = Hsv::default();
        for (p, t) in bgr
            .chunks_exact_mut(3)
            .zip(theirs.data_bytes().unwrap().chunks_exact(3))
        {
            let ours = hsv.convert([p[0], p[1], p[2]]);
            assert!(ours == t, "BGR {p:?}: ours {ours:?}, OpenCV's {t:?}");
        }
    }

    use super::super::clahe::Clahe;

    #[test]
    fn label_region_matches_opencv_hsv_clahe_and_label_image() {
        let config = crate::config::shipped();
        let v = &config.vision;
        let t = ColorTable::new(&config.colors);
        let (fw, fh) = (160usize, 90usize);
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as u8
        };
        // Grey board with colour patches of every class and random speckle.
        let mut frame = vec![0u8; fw * fh * 3];
        for (i, p) in frame.chunks_exact_mut(3).enumerate() {
            let (x, y) = (i % fw, i / fw);
            let base = [
                (x * 7 % 200) as u8,
                (y * 5 % 180) as u8,
                ((x + y) % 250) as u8,
            ];
            let patch = match (x / 20 + y / 15) % 5 {
                0 => [30, 40, 200],
                1 => [40, 190, 60],
                2 => [200, 80, 30],
                3 => [20, 200, 220],
                _ => base,
            };
            let n = next();
            for (c, (&a, &b)) in p.iter_mut().zip(patch.iter().zip(&base)) {
                *c = if n % 3 == 0 {
                    b
                } else {
                    a.saturating_add(n % 40)
                };
            }
        }
        let rect = Rect::new(13, 9, 131, 70);
        let (w, h) = (rect.width as usize, rect.height as usize);
        let mask: Vec<u8> = (0..w * h)
            .map(|i| if (i % w) + (i / w) > 20 { 255 } else { 0 })
            .collect();
        // OpenCV's way.
        let m = Mat::new_rows_cols_with_bytes::<Vec3b>(fh as i32, fw as i32, &frame).unwrap();
        let roi = Mat::roi(&m, rect).unwrap();
        let mut hsv = Mat::default();
        opencv::imgproc::cvt_color_def(&roi, &mut hsv, opencv::imgproc::COLOR_BGR2HSV).unwrap();
        let mut v_raw = Mat::default();
        opencv::core::extract_channel(&hsv, &mut v_raw, 2).unwrap();
        let tiles = v.clahe_tiles as i32;
        let mut clahe =
            opencv::imgproc::create_clahe(v.clahe_clip_limit, Size::new(tiles, tiles)).unwrap();
        let mut v_eq = Mat::default();
        clahe.apply(&v_raw, &mut v_eq).unwrap();
        let mut theirs = vec![0u8; w * h];
        t.label_image(
            hsv.data_bytes().unwrap(),
            v_eq.data_bytes().unwrap(),
            Some(&mask),
            &mut theirs,
        );
        // Ours.
        let region = BgrRegion {
            data: &frame,
            stride: fw * 3,
            x: rect.x as usize,
            y: rect.y as usize,
            width: w,
            height: h,
        };
        let mut ours = vec![9u8; 3];
        let mut cells = crate::vision::masks::Cells::default();
        for threads in [1, 2, 3] {
            t.label_region(
                &region,
                Some(&mask),
                &mut Clahe::new(v.clahe_tiles as usize, v.clahe_clip_limit),
                &mut LabelScratch::default(),
                &mut ours,
                &mut cells,
                threads,
            )
            .unwrap();
            assert_eq!(ours, theirs, "{threads} threads");
        }
        assert!(theirs.iter().filter(|&&l| l != 0).count() > w * h / 10);
        // Every labelled pixel's cell is marked for its class, and no other cell.
        let cw = w.div_ceil(4);
        for class in 0..t.names.len() {
            let marked: Vec<usize> = (0..w * h)
                .filter(|&i| usize::from(ours[i]) == class + 1)
                .map(|i| (i / w / 4) * cw + (i % w) / 4)
                .collect();
            for (c, &m) in cells.of(class).iter().enumerate() {
                assert_eq!(m != 0, marked.contains(&c), "class {class} cell {c}");
            }
        }
    }

    #[test]
    fn the_single_window_table_agrees_with_the_window_scan_and_overlaps_take_the_first() {
        let mut config = crate::config::shipped();
        // An overlapping window: hues 30..40 are both yellow's (18..36) and this one's.
        config.colors.insert(
            "zz".into(),
            ColorClass {
                hsv: vec![HsvRange {
                    h: [30, 40],
                    s: [50, 255],
                    v: [50, 255],
                }],
            },
        );
        let t = ColorTable::new(&config.colors);
        for h in 0..=255u8 {
            for s in (0..=255u8).step_by(5) {
                for v in (0..=255u8).step_by(5) {
                    assert_eq!(
                        t.label(h, s, v),
                        t.label_overlapping(h, s, v),
                        "{h},{s},{v}"
                    );
                }
            }
        }
        let mut out = [9u8; 4];
        t.label_image(
            &[2, 200, 0, 90, 30, 0],
            &[200, 200],
            Some(&[255, 255]),
            &mut out,
        );
        assert_eq!(out[1..], [0, 0, 0], "pixels past the input are 0");
    }

    #[test]
    fn red_wraps_and_each_pixel_gets_at_most_one_class() {
        let config = crate::config::shipped();
        let t = ColorTable::new(&config.colors);
        let red = 1 + t.names.iter().position(|n| n == "red").unwrap() as u8;
        assert_eq!(t.label(2, 200, 200), red);
        assert_eq!(t.label(176, 200, 200), red);
        assert_eq!(t.label(90, 30, 200), 0, "grey is no class");
        // Every (h, s, v) of a coarse grid maps to one label, and it is the one window holding it.
        for h in (0..180u8).step_by(3) {
            for s in (0..=255u8).step_by(15) {
                for v in (0..=255u8).step_by(15) {
                    let l = t.label(h, s, v);
                    let holders: Vec<usize> = config
                        .colors
                        .values()
                        .enumerate()
                        .filter(|(_, c)| {
                            c.hsv.iter().any(|w| {
                                (w.h[0]..=w.h[1]).contains(&h)
                                    && (w.s[0]..=w.s[1]).contains(&s)
                                    && (w.v[0]..=w.v[1]).contains(&v)
                            })
                        })
                        .map(|(i, _)| i + 1)
                        .collect();
                    assert!(holders.len() <= 1, "windows overlap at {h},{s},{v}");
                    assert_eq!(l as usize, holders.first().copied().unwrap_or(0));
                }
            }
        }
    }
}
