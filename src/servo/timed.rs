//! Our firmware's timed moves (firmware/visarm/motion.cpp) as pure arithmetic, in single
//! precision as on the AVR: one normalised trapezoidal profile shared by every channel,
//! stretched to whole frames until no channel exceeds its speed or acceleration limit. The
//! simulated firmware moves by it, and the host plans and times its `MOVE`s by it, so both
//! agree with the board on every duration.

use super::codec::CHANNELS;

/// The limits a `MOVE` keeps to (`[firmware]`, the same facts as rig.h).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimedLimits {
    /// Per channel, deg/s.
    pub speed_deg_per_s: [u16; CHANNELS],
    /// Per channel, deg/s².
    pub accel_deg_per_s2: [u16; CHANNELS],
    /// One servo frame, ms: durations are whole frames.
    pub frame_ms: u64,
}

impl TimedLimits {
    pub fn from_config(f: &crate::config::Firmware) -> Self {
        TimedLimits {
            speed_deg_per_s: f.speed_deg_per_s,
            accel_deg_per_s2: f.accel_deg_per_s2,
            frame_ms: f.frame_ms.max(1),
        }
    }

    /// The duration of a move of `travel_deg` per channel from rest to rest, ms (whole
    /// frames), as the firmware plans it.
    pub fn duration_ms(&self, travel_deg: &[f64; CHANNELS]) -> u64 {
        let to = travel_deg.map(|d| (d.abs() * 10.0).round().min(f64::from(i32::MAX)) as i32);
        u64::from(plan_move(self, &[0; CHANNELS], &to, 0).0)
    }
}

/// The fastest channel `ch` can travel `d` deg from rest to rest within its limits, s.
pub fn fastest_s(d: f64, v: f64, a: f64) -> f64 {
    if v <= 0.0 || a <= 0.0 {
        return f64::INFINITY;
    }
    if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

/// The normalised trapezoid of motion.cpp: accelerate over [0, f], cruise, decelerate.
pub fn profile(tau: f32, f: f32) -> f32 {
    if tau <= 0.0 {
        return 0.0;
    }
    if tau >= 1.0 {
        return 1.0;
    }
    let k = 1.0 / (2.0 * f * (1.0 - f));
    if tau < f {
        return tau * tau * k;
    }
    if tau > 1.0 - f {
        let r = 1.0 - tau;
        return 1.0 - r * r * k;
    }
    (tau - 0.5 * f) / (1.0 - f)
}

fn distance_deg(from: &[i32; CHANNELS], to: &[i32; CHANNELS], ch: usize) -> f32 {
    let d = to.get(ch).copied().unwrap_or(0) - from.get(ch).copied().unwrap_or(0);
    d.abs() as f32 / 10.0
}

/// The accelerating share that suits every channel for `t` s, or a negative value.
fn feasible_frac(p: &TimedLimits, from: &[i32; CHANNELS], to: &[i32; CHANNELS], t: f32) -> f32 {
    let mut lo = 0.0f32;
    let mut hi = 0.5f32;
    for (ch, (&v, &a)) in p
        .speed_deg_per_s
        .iter()
        .zip(&p.accel_deg_per_s2)
        .enumerate()
    {
        let d = distance_deg(from, to, ch);
        if d == 0.0 {
            continue;
        }
        let f_speed = 1.0 - d / (t * f32::from(v));
        if f_speed < hi {
            hi = f_speed;
        }
        let c = d / (t * t * f32::from(a));
        if c > 0.25 {
            return -1.0;
        }
        let f_accel = 0.5 * (1.0 - (1.0 - 4.0 * c).sqrt());
        if f_accel > lo {
            lo = f_accel;
        }
    }
    if lo > hi {
        return -1.0;
    }
    hi
}

/// motion.cpp `plan_move`: the duration (whole frames, ms) and the accelerating share.
pub fn plan_move(
    p: &TimedLimits,
    from: &[i32; CHANNELS],
    to: &[i32; CHANNELS],
    asked_ms: u32,
) -> (u32, f32) {
    let mut t = asked_ms as f32 / 1000.0;
    for (ch, (&v, &a)) in p
        .speed_deg_per_s
        .iter()
        .zip(&p.accel_deg_per_s2)
        .enumerate()
    {
        let d = distance_deg(from, to, ch);
        let (v, a) = (f32::from(v), f32::from(a));
        let own = if d >= v * v / a {
            d / v + v / a
        } else {
            2.0 * (d / a).sqrt()
        };
        if own > t {
            t = own;
        }
    }
    let frame = p.frame_ms as f32;
    let mut frames = (t * 1000.0 / frame - 1e-3).ceil() as u32;
    loop {
        frames = frames.max(1);
        let f = feasible_frac(p, from, to, frames as f32 * (frame / 1000.0));
        if f > 0.0 {
            let ms = u64::from(frames).saturating_mul(p.frame_ms);
            return (u32::try_from(ms).unwrap_or(u32::MAX), f);
        }
        frames += 1 + frames / 32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> TimedLimits {
        TimedLimits::from_config(&crate::config::Firmware::default())
    }

    #[test]
    fn durations_as_the_firmware_plans_them() {
        // docs/visarm-firmware.md: the shoulder's 30.5 deg sets 720 ms
        let (ms, f) = plan_move(&limits(), &[0; 6], &[400, -305, 200, 100, -100, 350], 300);
        assert_eq!(ms, 720);
        assert!(f > 0.0 && f <= 0.5);
        assert_eq!(plan_move(&limits(), &[0; 6], &[0; 6], 0).0, 20);
        assert_eq!(limits().duration_ms(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 240);
        assert_eq!(
            plan_move(&limits(), &[0; 6], &[50, 0, 0, 0, 0, 0], 1000).0,
            1000
        );
    }

    #[test]
    fn no_channel_exceeds_its_limits() {
        let l = limits();
        for d in [1, 7, 33, 150, 900, 1800] {
            for ch in 0..6 {
                let mut to = [0; 6];
                to[ch] = d;
                let (ms, _) = plan_move(&l, &[0; 6], &to, 0);
                let own = fastest_s(
                    f64::from(d) / 10.0,
                    f64::from(l.speed_deg_per_s[ch]),
                    f64::from(l.accel_deg_per_s2[ch]),
                );
                assert!(ms as f64 >= own * 1000.0 - 1.0, "{ch} {d}: {ms} < {own}");
                assert!(
                    (ms as f64) < own * 1000.0 + 2.0 * 20.0 + 0.1 * own * 1000.0,
                    "{ch} {d}: {ms}"
                );
            }
        }
    }
}
