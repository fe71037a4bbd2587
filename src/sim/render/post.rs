//! Sensor effects after the optics: a slight blur and per-pixel noise, both deterministic.

use crate::sim::rng::SimRng;

/// One 3x3 binomial blur pass ([1 2 1] / 4 horizontally, then vertically) over interleaved BGR;
/// edges repeat the border pixel. `scratch` is resized as needed.
pub fn blur_pass(bgr: &mut [u8], width_px: usize, height_px: usize, scratch: &mut Vec<u8>) {
    let row = 3 * width_px;
    scratch.resize(bgr.len(), 0);
    let tap =
        |l: u8, c: u8, r: u8| ((u16::from(l) + 2 * u16::from(c) + u16::from(r) + 2) >> 2) as u8;
    let last = row.saturating_sub(3);
    for (src, dst) in bgr.chunks_exact(row).zip(scratch.chunks_exact_mut(row)) {
        // Interior, branch-free so that it vectorises; then the first and last pixel.
        if let (Some(mid), Some(left), Some(centre), Some(right)) = (
            dst.get_mut(3..last),
            src.get(..last.saturating_sub(3)),
            src.get(3..last),
            src.get(6..),
        ) {
            for (((d, &l), &c), &r) in mid.iter_mut().zip(left).zip(centre).zip(right) {
                *d = tap(l, c, r);
            }
        }
        for i in (0..3).chain(last..row) {
            let Some(&c) = src.get(i) else { continue };
            // Off the row's ends the border pixel repeats.
            let l = i
                .checked_sub(3)
                .and_then(|j| src.get(j))
                .copied()
                .unwrap_or(c);
            let r = src.get(i + 3).copied().unwrap_or(c);
            if let Some(d) = dst.get_mut(i) {
                *d = tap(l, c, r);
            }
        }
    }
    let rows: Vec<&[u8]> = scratch.chunks_exact(row).collect();
    let pick = |y: usize| rows.get(y).copied().unwrap_or_default();
    for (y, out) in bgr.chunks_exact_mut(row).enumerate() {
        let (up, here) = (pick(y.saturating_sub(1)), pick(y));
        let down = pick((y + 1).min(height_px.saturating_sub(1)));
        for (((o, &a), &b), &c) in out.iter_mut().zip(up).zip(here).zip(down) {
            *o = tap(a, b, c);
        }
    }
}

/// Adds zero-mean Gaussian noise of `sigma` grey levels to every byte: 256 samples drawn per
/// frame (normalised to mean 0 and exactly `sigma`), picked by one random byte per image byte.
pub fn add_noise(bgr: &mut [u8], sigma: f64, rng: &mut SimRng) {
    if sigma <= 0.0 {
        return;
    }
    let draws: Vec<f64> = (0..256).map(|_| rng.normal()).collect();
    let mean = draws.iter().sum::<f64>() / 256.0;
    let sd = (draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / 256.0).sqrt();
    let table: Vec<i16> = draws
        .iter()
        .map(|d| (sigma * (d - mean) / sd).round().clamp(-255.0, 255.0) as i16)
        .collect();
    for chunk in bgr.chunks_mut(8) {
        let bits = rng.next_u64().to_le_bytes();
        for (b, &k) in chunk.iter_mut().zip(&bits) {
            let noise = table.get(usize::from(k)).copied().unwrap_or(0);
            *b = (i16::from(*b) + noise).clamp(0, 255) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_flat_images_and_spreads_a_dot() {
        let (w, h) = (5, 5);
        let mut flat = vec![100u8; w * h * 3];
        let mut scratch = Vec::new();
        blur_pass(&mut flat, w, h, &mut scratch);
        assert!(flat.iter().all(|&v| v == 100));
        let mut dot = vec![0u8; w * h * 3];
        dot[(2 * w + 2) * 3] = 160;
        blur_pass(&mut dot, w, h, &mut scratch);
        assert_eq!(dot[(2 * w + 2) * 3], 40);
        assert_eq!(dot[(2 * w + 1) * 3], 20);
        assert_eq!(dot[(w + 1) * 3], 10);
        assert_eq!(dot[(2 * w + 2) * 3 + 1], 0, "channels stay apart");
    }

    #[test]
    fn noise_has_the_requested_spread() {
        let mut img = vec![128u8; 200_000];
        add_noise(&mut img, 4.0, &mut SimRng::new(3));
        let n = img.len() as f64;
        let mean = img.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = img
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!((mean - 128.0).abs() < 0.1, "{mean}");
        assert!((var.sqrt() - 4.0).abs() < 0.3, "{}", var.sqrt());
    }
}
