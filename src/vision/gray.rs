//! BGR to grey as OpenCV's `COLOR_BGR2GRAY` computes it for 8-bit images (the same fixed-point
//! weights and rounding, so registration sees the same pixels), into a buffer kept from frame
//! to frame. Written out because the per-frame path should wake no OpenCV worker threads:
//! after a parallel call they spin for a while on the cores the detection's threads want, and
//! a fresh 1 MB image a frame costs page faults.

use super::VisionError;
use super::parallel::run_all;
use opencv::core::{CV_8UC1, Mat, Scalar};
use opencv::prelude::*;

/// OpenCV's BT.601 luma weights in 15-bit fixed point (imgproc's `B2GRAY`, `G2GRAY`,
/// `R2GRAY`, `gray_shift`: they sum to 2^15).
const B_WEIGHT: u32 = 3735;
const G_WEIGHT: u32 = 19235;
const R_WEIGHT: u32 = 9798;
const SHIFT: u32 = 15;

/// Grey of one BGR pixel.
fn luma(b: u8, g: u8, r: u8) -> u8 {
    let sum = u32::from(b) * B_WEIGHT + u32::from(g) * G_WEIGHT + u32::from(r) * R_WEIGHT;
    ((sum + (1 << (SHIFT - 1))) >> SHIFT) as u8
}

/// Grey of every pixel of `bgr` (3 bytes a pixel) into `gray` (1 byte a pixel).
pub fn bgr_to_gray(bgr: &[u8], gray: &mut [u8]) {
    let (pixels, _) = bgr.as_chunks::<3>();
    for (&[b, g, r], out) in pixels.iter().zip(gray.iter_mut()) {
        *out = luma(b, g, r);
    }
}

/// The grey image of a `width` x `height` BGR frame into `gray`, reallocated only when the
/// size changes.
pub fn gray_into(bgr: &[u8], width: i32, height: i32, gray: &mut Mat) -> Result<(), VisionError> {
    gray_into_threads(bgr, width, height, gray, 1)
}

/// `gray_into` with the rows shared out over `threads` threads (the calling one first).
pub fn gray_into_threads(
    bgr: &[u8],
    width: i32,
    height: i32,
    gray: &mut Mat,
    threads: usize,
) -> Result<(), VisionError> {
    if gray.rows() != height || gray.cols() != width || gray.typ() != CV_8UC1 {
        *gray = Mat::new_rows_cols_with_default(height, width, CV_8UC1, Scalar::all(0.0))?;
    }
    let pixels = (width.max(0) as usize) * (height.max(0) as usize);
    if bgr.len() != pixels * 3 {
        return Err(VisionError::Frame(format!(
            "{} bytes for a {width}x{height} BGR frame (expected {})",
            bgr.len(),
            pixels * 3
        )));
    }
    let (w, h) = (width.max(1) as usize, height.max(0) as usize);
    let band = h.div_ceil(threads.max(1)).max(1) * w;
    let jobs: Vec<_> = gray
        .data_bytes_mut()?
        .chunks_mut(band)
        .zip(bgr.chunks(band * 3))
        .map(|(out, bgr)| move || bgr_to_gray(bgr, out))
        .collect();
    run_all(jobs)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// OpenCV's grey of `rows` x `cols` BGR bytes.
    fn opencv_gray(bgr: &[u8], rows: i32, cols: i32) -> Vec<u8> {
        let mat = Mat::new_rows_cols_with_bytes::<opencv::core::Vec3b>(rows, cols, bgr).unwrap();
        let mut g = Mat::default();
        opencv::imgproc::cvt_color_def(&mat, &mut g, opencv::imgproc::COLOR_BGR2GRAY).unwrap();
        g.data_bytes().unwrap().to_vec()
    }

    #[test]
    fn every_colour_greys_as_opencv_greys_it() {
        // Every 3rd level of each channel and both ends: 88^3 colours cover the rounding.
        let levels: Vec<u8> = (0..=255u8).step_by(3).chain([254, 255]).collect();
        let mut bgr = Vec::new();
        for &b in &levels {
            for &g in &levels {
                for &r in &levels {
                    bgr.extend([b, g, r]);
                }
            }
        }
        let n = levels.len() as i32;
        let (rows, cols) = (n, n * n);
        let mut ours = Mat::default();
        gray_into(&bgr, cols, rows, &mut ours).unwrap();
        assert_eq!(
            ours.data_bytes().unwrap(),
            opencv_gray(&bgr, rows, cols).as_slice()
        );
        // The buffer is reused for the next frame of the same size.
        let before = ours.data();
        let dark = vec![7u8; bgr.len()];
        gray_into(&dark, cols, rows, &mut ours).unwrap();
        assert_eq!(ours.data(), before);
        assert_eq!(
            ours.data_bytes().unwrap(),
            opencv_gray(&dark, rows, cols).as_slice()
        );
    }

    #[test]
    fn the_rows_shared_out_over_threads_grey_alike() {
        // 7 rows over 1 to 4 threads: bands of unequal length, the last one short.
        let (rows, cols) = (7, 5);
        let bgr: Vec<u8> = (0..rows * cols * 3).map(|i| (i * 37 % 256) as u8).collect();
        let expected = opencv_gray(&bgr, rows, cols);
        for threads in 1..=4 {
            let mut g = Mat::default();
            gray_into_threads(&bgr, cols, rows, &mut g, threads).unwrap();
            assert_eq!(
                g.data_bytes().unwrap(),
                expected.as_slice(),
                "{threads} threads"
            );
        }
    }

    #[test]
    fn a_frame_of_the_wrong_length_is_an_error() {
        let mut g = Mat::default();
        assert!(gray_into(&[0; 10], 2, 2, &mut g).is_err());
    }
}
