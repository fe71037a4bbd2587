//! Sensor effects after the optics: a slight blur and per-pixel noise, both deterministic.

use crate::sim::rng::SimRng;

/// One 3x3 binomial blur pass ([1 2 1] / 4 horizontally, then vertically) over interleaved BGR;
/// edges repeat the border pixel. `scratch` is resized as needed.
pub fn blur_pass(bgr: &mut [u8], width_px: usize, height_px: usize, scratch: &mut Vec<u8>) {
    let row = 3 * width_px;
    scratch.resize(bgr.len(), 0);
    let tap =
        |l: u8, c: u8, r: u8| ((u16::from(l) + 2 * u16::from(c) + u16::from(r) + 2) >> 2) as u8;
    for (src, dst) in bgr.chunks_exact(row).zip(scratch.chunks_exact_mut(row)) {
        // Interior, branch-free so that it vectorises; then the first and last pixel.
        for (((d, &l), &c), &r) in dst[3..row - 3]
            .iter_mut()
            .zip(&src[..row - 6])
            .zip(&src[3..row - 3])
            .zip(&src[6..])
        {
            *d = tap(l, c, r);
        }
        for i in (0..3).chain(row - 3..row) {
            let l = if i >= 3 { src[i - 3] } else { src[i] };
            let r = if i + 3 < row { src[i + 3] } else { src[i] };
            dst[i] = tap(l, src[i], r);
        }
    }
    for y in 0..height_px {
        let up = &scratch[y.saturating_sub(1) * row..][..row];
        let here = &scratch[y * row..][..row];
        let down = &scratch[(y + 1).min(height_px - 1) * row..][..row];
        let out = &mut bgr[y * row..][..row];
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
            *b = (i16::from(*b) + table[usize::from(k)]).clamp(0, 255) as u8;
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
