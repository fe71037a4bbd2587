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
        ColorTable {
            names,
            windows,
            by_hue,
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
    pub fn label_image(&self, hsv: &[u8], v_eq: &[u8], mask: Option<&[u8]>, out: &mut [u8]) {
        for (i, slot) in out.iter_mut().enumerate() {
            let keep = mask.is_none_or(|m| m.get(i).is_some_and(|&b| b != 0));
            *slot = match (keep, hsv.get(3 * i..3 * i + 2), v_eq.get(i)) {
                (true, Some(&[h, s]), Some(&v)) => self.label(h, s, v),
                _ => 0,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
