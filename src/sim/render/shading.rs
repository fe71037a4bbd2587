//! Lighting: one directional light plus ambient, a light level and a colour temperature.

use nalgebra::Vector3;

/// Share of the light that reaches every surface regardless of its orientation.
const AMBIENT: f64 = 0.45;
/// Share that follows Lambert's cosine law.
const DIFFUSE: f64 = 0.6;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shading {
    /// Unit vector towards the light, robot frame.
    pub to_light: Vector3<f64>,
    /// Per-channel gain (B, G, R): light level times the colour temperature's tint.
    pub gain_bgr: [f64; 3],
}

impl Shading {
    pub fn new(
        light_level: f64,
        color_temperature_k: f64,
        azimuth_deg: f64,
        elevation_deg: f64,
    ) -> Self {
        let (sa, ca) = azimuth_deg.to_radians().sin_cos();
        let (se, ce) = elevation_deg.to_radians().sin_cos();
        let tint = temperature_tint_bgr(color_temperature_k);
        Shading {
            to_light: Vector3::new(ce * ca, ce * sa, se),
            gain_bgr: tint.map(|t| t * light_level),
        }
    }

    /// Brightness of a surface with unit normal `n` (robot frame).
    pub fn factor(&self, n: &Vector3<f64>) -> f64 {
        AMBIENT + DIFFUSE * n.dot(&self.to_light).max(0.0)
    }

    /// A lit colour: base BGR times the surface factor and the channel gains, saturated.
    pub fn lit(&self, base_bgr: [f64; 3], factor: f64) -> [u8; 3] {
        zip3(base_bgr, self.gain_bgr, |base, gain| {
            (base * factor * gain).round().clamp(0.0, 255.0) as u8
        })
    }
}

/// Relative B, G, R of a black body at `kelvin`, 1.0 at 6500 K (Tanner Helland's fit).
pub fn temperature_tint_bgr(kelvin: f64) -> [f64; 3] {
    fn rgb(kelvin: f64) -> [f64; 3] {
        let t = kelvin / 100.0;
        let r = if t <= 66.0 {
            255.0
        } else {
            329.698_727_446 * (t - 60.0).powf(-0.133_204_759_2)
        };
        let g = if t <= 66.0 {
            99.470_802_586_1 * t.ln() - 161.119_568_166_1
        } else {
            288.122_169_528_3 * (t - 60.0).powf(-0.075_514_849_2)
        };
        let b = if t >= 66.0 {
            255.0
        } else if t <= 19.0 {
            0.0
        } else {
            138.517_731_223_1 * (t - 10.0).ln() - 305.044_792_730_7
        };
        [r, g, b].map(|c: f64| c.clamp(0.0, 255.0))
    }
    let [r, g, b] = rgb(kelvin);
    let [r0, g0, b0] = rgb(6500.0);
    [b / b0, g / g0, r / r0]
}

/// `f` applied to the matching channels of two colours.
pub(super) fn zip3<A: Copy, B: Copy, R>(a: [A; 3], b: [B; 3], f: impl Fn(A, B) -> R) -> [R; 3] {
    let ([a0, a1, a2], [b0, b1, b2]) = (a, b);
    [f(a0, b0), f(a1, b1), f(a2, b2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neutral_at_6500_and_warmer_below() {
        let n = temperature_tint_bgr(6500.0);
        assert!(n.iter().all(|c| (c - 1.0).abs() < 1e-9));
        let warm = temperature_tint_bgr(3500.0);
        assert!(warm[0] < warm[1] && warm[1] < warm[2], "{warm:?}");
    }

    #[test]
    fn top_faces_are_brighter_than_sides_under_a_high_light() {
        let s = Shading::new(1.0, 6500.0, 30.0, 60.0);
        assert!(s.factor(&Vector3::z()) > s.factor(&Vector3::x()));
        assert!(s.factor(&-Vector3::x()) < s.factor(&Vector3::x()));
    }
}
