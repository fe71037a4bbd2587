//! Colour classes: every pixel of one HSV image (V equalised) goes to at most one class, the
//! first whose window holds it; red's two windows wrap around H = 0/179.

use crate::config::{ColorClass, HsvRange};
use std::collections::BTreeMap;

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
        ColorTable {
            names,
            windows,
            by_hue,
            single,
        }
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
