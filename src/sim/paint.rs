//! Cube paint: a colour inside the config's HSV window for the class, with a slight per-cube
//! variation, and the HSV to BGR conversion the renderer uses.

use super::rng::SimRng;
use crate::config::ColorClass;

/// OpenCV-scaled HSV: H 0..180, S and V 0..255.
pub type HsvPaint = [f64; 3];

/// A paint well inside the first window of `class`, jittered by up to `jitter` of the window's
/// width in each channel. Saturation and value sit in the upper part of their windows so that
/// the darker side faces still fall inside the window under nominal light.
pub fn paint_for(class: &ColorClass, jitter: f64, rng: &mut SimRng) -> HsvPaint {
    // Validation gives every class 1 to 4 windows; without one, any colour is as good.
    let full = crate::config::HsvRange {
        h: [0, 179],
        s: [0, 255],
        v: [0, 255],
    };
    let w = class.hsv.first().copied().unwrap_or(full);
    let pick = |lo: u8, hi: u8, at: f64, rng: &mut SimRng| {
        let (lo, hi) = (f64::from(lo), f64::from(hi));
        let span = hi - lo;
        (lo + at * span + rng.range(-jitter, jitter) * span).clamp(lo, hi)
    };
    [
        pick(w.h[0], w.h[1], 0.5, rng),
        pick(w.s[0], w.s[1], 0.7, rng),
        pick(w.v[0], w.v[1], 0.78, rng),
    ]
}

/// OpenCV HSV (H 0..180) to BGR in 0..255 as floats.
pub fn hsv_to_bgr(hsv: HsvPaint) -> [f64; 3] {
    let h = (hsv[0] * 2.0).rem_euclid(360.0) / 60.0;
    let s = (hsv[1] / 255.0).clamp(0.0, 1.0);
    let v = hsv[2].clamp(0.0, 255.0);
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let m = v - c;
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [b + m, g + m, r + m]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primary_hues_convert() {
        let red = hsv_to_bgr([0.0, 255.0, 255.0]);
        let green = hsv_to_bgr([60.0, 255.0, 255.0]);
        let blue = hsv_to_bgr([120.0, 255.0, 255.0]);
        assert_eq!(red.map(|c| c.round()), [0.0, 0.0, 255.0]);
        assert_eq!(green.map(|c| c.round()), [0.0, 255.0, 0.0]);
        assert_eq!(blue.map(|c| c.round()), [255.0, 0.0, 0.0]);
    }
}
