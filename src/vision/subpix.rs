//! Sub-pixel corner refinement on a grey byte image, as OpenCV's `cornerSubPix` computes it
//! (the Gaussian-weighted gradient normal equations, iterated from the start point), with the
//! same sampling, precision and stopping rule, so the corners come out bit for bit the same.
//! Written out because the per-frame registration refines some 60 corners a frame, and
//! OpenCV's call allocates a patch image per iteration: most of its time went there.
//!
//! The patch is sampled as OpenCV's `getRectSubPix` does for 8-bit input and float output
//! when it lies inside the image (its running-weight bilinear form). A corner whose patch
//! reaches the image's edge is handed back as `None`: the caller refines it with OpenCV,
//! which pads the patch by replicating the border.

/// The Gaussian weights of one window size, kept between calls.
#[derive(Debug, Clone, PartialEq)]
pub struct SubpixWindow {
    half: usize,
    weights: Vec<f32>,
    /// The sampled patch, `side + 2` squared.
    patch: Vec<f32>,
}

/// When to stop iterating: after `max_iterations`, or once a step moves the corner less than
/// `epsilon_px`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubpixStop {
    pub max_iterations: u32,
    pub epsilon_px: f64,
}

/// OpenCV's own cap on the iterations, whatever the criteria ask.
const MAX_ITERATIONS: u32 = 100;

/// A grey image's bytes, `width` a row.
#[derive(Debug, Clone, Copy)]
pub struct GrayBytes<'a> {
    pub bytes: &'a [u8],
    pub width: usize,
    pub height: usize,
}

impl SubpixWindow {
    /// The weights for a search window of `2 * half + 1` pixels a side (`half` > 0), no zero
    /// zone.
    pub fn new(half: usize) -> Self {
        let side = 2 * half + 1;
        let h = half.max(1) as f32;
        let mut weights = Vec::with_capacity(side * side);
        for i in 0..side {
            let y = (i as f32 - half as f32) / h;
            let vy = (-y * y).exp();
            for j in 0..side {
                let x = (j as f32 - half as f32) / h;
                weights.push(vy * (-x * x).exp());
            }
        }
        SubpixWindow {
            half,
            weights,
            patch: vec![0.0; (side + 2) * (side + 2)],
        }
    }

    pub fn half(&self) -> usize {
        self.half
    }

    /// `start` refined; `None` when the patch would reach past the image's edge (not sampled
    /// here, see the module's note).
    pub fn refine(
        &mut self,
        image: &GrayBytes<'_>,
        start: [f32; 2],
        stop: SubpixStop,
    ) -> Option<[f32; 2]> {
        self.refine_outcome(image, start, stop).map(|(at, _)| at)
    }

    /// `refine`, and whether it refined: false when it took no step (a flat patch) or ran off
    /// its window (then `start` is handed back, as OpenCV does).
    pub fn refine_outcome(
        &mut self,
        image: &GrayBytes<'_>,
        start: [f32; 2],
        stop: SubpixStop,
    ) -> Option<([f32; 2], bool)> {
        let side = 2 * self.half + 1;
        let wide = side + 2;
        let max_iterations = stop.max_iterations.clamp(1, MAX_ITERATIONS);
        let eps = stop.epsilon_px.max(0.0).powi(2);
        let half = self.half as f64;
        let mut at = start;
        let (mut iteration, mut stepped) = (0, false);
        loop {
            self.sample(image, at)?;
            let (mut a, mut b, mut c, mut bb1, mut bb2) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
            for i in 0..side {
                let py = i as f64 - half;
                let row = (i + 1) * wide + 1;
                let (Some(up), Some(mid), Some(down), Some(w)) = (
                    self.patch.get(row - wide..row - wide + side),
                    self.patch.get(row - 1..row + side + 1),
                    self.patch.get(row + wide..row + wide + side),
                    self.weights.get(i * side..(i + 1) * side),
                ) else {
                    return None;
                };
                for (j, (((&u, &d), lr), &m)) in
                    up.iter().zip(down).zip(mid.windows(3)).zip(w).enumerate()
                {
                    let (Some(&l), Some(&r)) = (lr.first(), lr.get(2)) else {
                        continue;
                    };
                    let m = f64::from(m);
                    let gx = f64::from(r - l);
                    let gy = f64::from(d - u);
                    let gxx = gx * gx * m;
                    let gxy = gx * gy * m;
                    let gyy = gy * gy * m;
                    let px = j as f64 - half;
                    a += gxx;
                    b += gxy;
                    c += gyy;
                    bb1 += gxx * px + gxy * py;
                    bb2 += gxy * px + gyy * py;
                }
            }
            let det = a * c - b * b;
            if det.abs() <= f64::EPSILON * f64::EPSILON {
                break;
            }
            let scale = 1.0 / det;
            let next = [
                (f64::from(at[0]) + c * scale * bb1 - b * scale * bb2) as f32,
                (f64::from(at[1]) - b * scale * bb1 + a * scale * bb2) as f32,
            ];
            let (dx, dy) = (next[0] - at[0], next[1] - at[1]);
            let err = f64::from(dx * dx + dy * dy);
            at = next;
            stepped = true;
            if at[0] < 0.0
                || at[0] >= image.width as f32
                || at[1] < 0.0
                || at[1] >= image.height as f32
            {
                break;
            }
            iteration += 1;
            if iteration >= max_iterations || err <= eps {
                break;
            }
        }
        // Drifted out of the window: poor convergence, the start point stands.
        let reach = self.half as f32;
        if (at[0] - start[0]).abs() > reach || (at[1] - start[1]).abs() > reach {
            return Some((start, false));
        }
        Some((at, stepped))
    }

    /// The `side + 2` square patch centred on `at`, bilinear in OpenCV's running-weight form;
    /// `None` when it reaches the image's last row or column or beyond.
    fn sample(&mut self, image: &GrayBytes<'_>, at: [f32; 2]) -> Option<()> {
        let wide = 2 * self.half + 3;
        let offset = (wide - 1) as f32 * 0.5;
        let (cx, cy) = (at[0] - offset, at[1] - offset);
        let (fx, fy) = (cx.floor(), cy.floor());
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx as usize, fy as usize);
        if ix + wide >= image.width || iy + wide >= image.height {
            return None;
        }
        let a = (cx - fx).max(0.0001);
        let b = cy - fy;
        let a12 = a * (1.0 - b);
        let a22 = a * b;
        let b1 = 1.0 - b;
        let b2 = b;
        let s = (1.0 - f64::from(a)) / f64::from(a);
        let stride = image.width;
        for (r, out) in self.patch.chunks_exact_mut(wide).enumerate() {
            let top = (iy + r) * stride + ix;
            let upper = image.bytes.get(top..top + wide + 1)?;
            let lower = image.bytes.get(top + stride..top + stride + wide + 1)?;
            let (&u0, &l0) = (upper.first()?, lower.first()?);
            let mut prev = (1.0 - a) * (b1 * f32::from(u0) + b2 * f32::from(l0));
            for ((o, &u), &l) in out
                .iter_mut()
                .zip(upper.iter().skip(1))
                .zip(lower.iter().skip(1))
            {
                let t = a12 * f32::from(u) + a22 * f32::from(l);
                *o = prev + t;
                prev = (f64::from(t) * s) as f32;
            }
        }
        Some(())
    }
}
