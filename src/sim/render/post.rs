//! Sensor effects after the optics: a slight blur and per-pixel noise, both deterministic.

use crate::sim::rng::SimRng;

/// Gaussian noise samples drawn once per frame and indexed at random per byte.
const NOISE_TABLE_BITS: u32 = 12;

/// One 3x3 binomial blur pass ([1 2 1] / 4 horizontally, then vertically) over interleaved BGR;
/// edges repeat the border pixel. `scratch` is resized as needed.
pub fn blur_pass(bgr: &mut [u8], width_px: usize, height_px: usize, scratch: &mut Vec<u8>) {
    let row = 3 * width_px;
    scratch.resize(bgr.len(), 0);
    for (src, dst) in bgr.chunks_exact(row).zip(scratch.chunks_exact_mut(row)) {
        for i in 0..row {
            let l = if i >= 3 { src[i - 3] } else { src[i] };
            let r = if i + 3 < row { src[i + 3] } else { src[i] };
            dst[i] = ((u16::from(l) + 2 * u16::from(src[i]) + u16::from(r) + 2) >> 2) as u8;
        }
    }
    for y in 0..height_px {
        let up = y.saturating_sub(1) * row;
        let here = y * row;
        let down = (y + 1).min(height_px - 1) * row;
        let out = &mut bgr[here..here + row];
        for i in 0..row {
            let s = u16::from(scratch[up + i])
                + 2 * u16::from(scratch[here + i])
                + u16::from(scratch[down + i]);
            out[i] = ((s + 2) >> 2) as u8;
        }
    }
}

/// Adds zero-mean Gaussian noise of `sigma` grey levels to every byte.
pub fn add_noise(bgr: &mut [u8], sigma: f64, rng: &mut SimRng) {
    if sigma <= 0.0 {
        return;
    }
    let table: Vec<i16> = (0..1usize << NOISE_TABLE_BITS)
        .map(|_| (sigma * rng.normal()).round().clamp(-255.0, 255.0) as i16)
        .collect();
    let mask = (1u64 << NOISE_TABLE_BITS) - 1;
    let per_draw = (64 / NOISE_TABLE_BITS) as usize;
    for chunk in bgr.chunks_mut(per_draw) {
        let mut bits = rng.next_u64();
        for b in chunk {
            let n = table[(bits & mask) as usize];
            bits >>= NOISE_TABLE_BITS;
            *b = (i16::from(*b) + n).clamp(0, 255) as u8;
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
