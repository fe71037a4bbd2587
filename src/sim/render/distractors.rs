//! Optional distractors the vision must reject: a skin-tone, hand-like blob (a palm and four
//! fingers) and a glare spot, placed at random from the frame's seed.

use crate::sim::rng::SimRng;

/// Skin tone, B G R (hue about 10 in OpenCV's scale, moderate saturation).
const SKIN_BGR: [f32; 3] = [120.0, 150.0, 205.0];
/// Peak brightness added by the glare spot, grey levels, and its radius (1 sigma), px.
const GLARE_PEAK: f32 = 140.0;
const GLARE_SIGMA_PX: f32 = 45.0;

pub fn draw_distractors(
    bgr: &mut [u8],
    width_px: usize,
    height_px: usize,
    light_gain: f32,
    rng: &mut SimRng,
) {
    let (w, h) = (width_px as f32, height_px as f32);
    // A hand reaching in from the top edge.
    let palm_u = rng.range(0.2, 0.8) as f32 * w;
    let palm_v = rng.range(0.05, 0.3) as f32 * h;
    let scale = rng.range(0.8, 1.2) as f32 * h / 720.0;
    let skin = SKIN_BGR.map(|c| (c * light_gain).min(255.0));
    fill_ellipse(
        bgr,
        width_px,
        height_px,
        (palm_u, palm_v),
        (70.0 * scale, 55.0 * scale),
        skin,
    );
    for f in 0..4 {
        let du = (f as f32 - 1.5) * 28.0 * scale;
        fill_ellipse(
            bgr,
            width_px,
            height_px,
            (palm_u + du, palm_v + 75.0 * scale),
            (11.0 * scale, 38.0 * scale),
            skin,
        );
    }
    // A glare spot somewhere in the middle of the view.
    let gu = rng.range(0.25, 0.75) as f32 * w;
    let gv = rng.range(0.25, 0.65) as f32 * h;
    let reach = 3.0 * GLARE_SIGMA_PX;
    let (u0, u1) = (
        (gu - reach).max(0.0) as usize,
        ((gu + reach) as usize).min(width_px - 1),
    );
    let (v0, v1) = (
        (gv - reach).max(0.0) as usize,
        ((gv + reach) as usize).min(height_px - 1),
    );
    for v in v0..=v1 {
        for u in u0..=u1 {
            let d2 = (u as f32 - gu).powi(2) + (v as f32 - gv).powi(2);
            let add =
                GLARE_PEAK * light_gain * (-d2 / (2.0 * GLARE_SIGMA_PX * GLARE_SIGMA_PX)).exp();
            let i = 3 * (v * width_px + u);
            for b in bgr.get_mut(i..i + 3).into_iter().flatten() {
                *b = (f32::from(*b) + add).min(255.0) as u8;
            }
        }
    }
}

fn fill_ellipse(
    bgr: &mut [u8],
    w: usize,
    h: usize,
    centre: (f32, f32),
    radii: (f32, f32),
    colour: [f32; 3],
) {
    let (cu, cv) = centre;
    let (ru, rv) = radii;
    let u0 = (cu - ru).floor().max(0.0) as usize;
    let v0 = (cv - rv).floor().max(0.0) as usize;
    let u1 = ((cu + ru).ceil() as usize).min(w - 1);
    let v1 = ((cv + rv).ceil() as usize).min(h - 1);
    let px = colour.map(|c| c.round() as u8);
    for v in v0..=v1 {
        for u in u0..=u1 {
            let e = ((u as f32 - cu) / ru).powi(2) + ((v as f32 - cv) / rv).powi(2);
            let i = 3 * (v * w + u);
            if e <= 1.0
                && let Some(out) = bgr.get_mut(i..i + 3)
            {
                out.copy_from_slice(&px);
            }
        }
    }
}
