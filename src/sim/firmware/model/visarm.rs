//! Our firmware (firmware/visarm, docs/visarm-firmware.md) in the firmware model: the same Uno,
//! UART, rings, boot and original `SET`/`GET`, plus `HELLO`, `LIMITS`, the timed all-joint
//! `MOVE` interpolated frame by frame, `STOP`, the dead-man and the reset cause. The motion
//! arithmetic is the sketch's own (`motion.cpp`), in single precision as on the AVR, so the
//! planned durations and interpolated angles are the same numbers the board prints.

use super::{CHANNELS, Firmware, ms_to_ns, ns_to_ms_floor};
use crate::servo::codec::ServoDeg;
use crate::servo::dialect::tenths_text;
use crate::servo::timed::{TimedLimits, plan_move, profile};

/// The firmware version this model follows (rig.h VISARM_VERSION).
pub const VISARM_VERSION: &str = "0.1.0";
/// Its protocol revision (rig.h VISARM_PROTO).
const VISARM_PROTO: u32 = 1;
/// The servo range in tenths of a degree (±90°, as the original).
const LIMIT_TENTHS: i32 = 900;
/// Whole numbers beyond this are refused while parsing, like the sketch's `parse_tenths`.
const PARSE_MAX: i32 = 100_000;

/// The constants our firmware enforces (from `[firmware]`, the same facts as rig.h).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VisarmParams {
    /// Per-channel speed and acceleration limits and the frame.
    pub limits: TimedLimits,
    pub frame_ms: u64,
    pub deadman_ms: u64,
    pub max_move_ms: u64,
}

impl VisarmParams {
    pub fn from_config(f: &crate::config::Firmware) -> Self {
        VisarmParams {
            limits: TimedLimits::from_config(f),
            frame_ms: f.frame_ms.max(1),
            deadman_ms: f.deadman_ms,
            max_move_ms: f.max_move_ms,
        }
    }
}

/// A `MOVE` under way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Timed {
    from: [i32; CHANNELS],
    to: [i32; CHANNELS],
    duration_ms: u32,
    frac: f32,
    start_ns: u64,
    frames_done: u32,
    report_done: bool,
    reset_at_ns: Option<u64>,
    /// 1, or `STALL_FACTOR` under the `stall` fault: the servos lag the interpolator that much.
    slowdown: u64,
}

impl Timed {
    /// How far along the profile the servos are `elapsed_ms` after the start, ms.
    fn motion_ms(&self, elapsed_ms: u64) -> u32 {
        u32::try_from(elapsed_ms / self.slowdown.max(1)).unwrap_or(u32::MAX)
    }

    /// When the sketch next acts on its own: the next frame, the dead-man, or a brownout.
    pub(super) fn due_ns(&self, p: &VisarmParams, last_line_ns: u64) -> u64 {
        let frame = self.start_ns.saturating_add(ms_to_ns(
            u64::from(self.frames_done + 1).saturating_mul(p.frame_ms),
        ));
        // millis() - last > deadman: the first whole ms after it
        let deadman = last_line_ns.saturating_add(ms_to_ns(p.deadman_ms + 1));
        frame.min(deadman).min(self.reset_at_ns.unwrap_or(u64::MAX))
    }

    /// The PWM's angles at `now_ns`, deg: the last frame written by then.
    pub(super) fn deg_at(&self, now_ns: u64, frame_ms: u64) -> [f64; CHANNELS] {
        let frames = now_ns.saturating_sub(self.start_ns) / ms_to_ns(frame_ms.max(1));
        let t_ms = self.motion_ms(frames.saturating_mul(frame_ms));
        let mut out = [0.0; CHANNELS];
        for (ch, slot) in out.iter_mut().enumerate() {
            *slot = f64::from(self.at(ch, t_ms)) / 10.0;
        }
        out
    }

    /// Channel `ch` at `t_ms` after the start, tenths (motion.cpp `move_at`).
    fn at(&self, ch: usize, t_ms: u32) -> i32 {
        let (Some(&from), Some(&to)) = (self.from.get(ch), self.to.get(ch)) else {
            return 0;
        };
        if t_ms >= self.duration_ms {
            return to;
        }
        let s = profile(t_ms as f32 / self.duration_ms as f32, self.frac);
        let p = from as f32 + (to - from) as f32 * s;
        p.round() as i32
    }

    fn all_at(&self, t_ms: u32) -> [i32; CHANNELS] {
        let mut out = [0; CHANNELS];
        for (ch, slot) in out.iter_mut().enumerate() {
            *slot = self.at(ch, t_ms);
        }
        out
    }
}

/// The sketch's `parse_tenths`: one number with at most one decimal, in tenths; advances `p`.
fn parse_tenths(s: &[u8], p: &mut usize) -> Option<i32> {
    let at = |i: usize| s.get(i).copied().unwrap_or(0);
    while at(*p) == b' ' || at(*p) == b'\t' {
        *p += 1;
    }
    let mut neg = false;
    if at(*p) == b'-' || at(*p) == b'+' {
        neg = at(*p) == b'-';
        *p += 1;
    }
    if !at(*p).is_ascii_digit() {
        return None;
    }
    let mut v: i32 = 0;
    while at(*p).is_ascii_digit() {
        v = v * 10 + i32::from(at(*p) - b'0');
        *p += 1;
        if v > PARSE_MAX {
            return None;
        }
    }
    v *= 10;
    if at(*p) == b'.' {
        *p += 1;
        if !at(*p).is_ascii_digit() {
            return None;
        }
        v += i32::from(at(*p) - b'0');
        *p += 1;
    }
    if !matches!(at(*p), 0 | b' ' | b'\t') {
        return None;
    }
    Some(if neg { -v } else { v })
}

/// `w` as a whole word at the start of `s`.
fn is_word(s: &[u8], w: &[u8]) -> bool {
    s.starts_with(w) && matches!(s.get(w.len()).copied().unwrap_or(0), 0 | b' ' | b'\t')
}

fn angles_line(word: &str, tenths: &[i32; CHANNELS]) -> String {
    let mut line = word.to_string();
    for t in tenths {
        line.push(' ');
        line.push_str(&tenths_text(*t));
    }
    line
}

/// The sketch's rounding of tenths to a whole degree (half away from zero).
fn whole_deg(t: i32) -> i32 {
    if t >= 0 {
        (t + 5) / 10
    } else {
        -((-t + 5) / 10)
    }
}

impl Firmware {
    /// One trimmed line, as our sketch's `handle_line` answers it (the echo first).
    pub(super) fn visarm_command(&mut self, t: u64, line: &[u8]) {
        self.last_line_ns = t;
        let mut echo = b"RAW: '".to_vec();
        echo.extend_from_slice(line);
        echo.push(b'\'');
        self.emit_line(t, &echo, false);
        if line.starts_with(b"SET") {
            if self.timed.is_some() {
                self.reply(t, "ERR BUSY");
                return;
            }
            // The sketch rounds its tenths to whole degrees and steps from there.
            self.physical = self.tenths.map(whole_deg);
            let (count, values) = super::scan_set(line);
            self.emit_line(t, format!("COUNT={count}").as_bytes(), false);
            self.block_on_tx(t);
            if count == 6 {
                let start = self.blocked_until_ns.max(t);
                self.start_set(start, values);
            } else {
                self.reply(t, "ERR BAD_FORMAT");
            }
        } else if line.starts_with(b"GET") {
            let text = angles_line("ANGLES", &self.tenths);
            self.reply(t, &text);
        } else if is_word(line, b"STOP") {
            self.halt(t, "STOPPED");
        } else if is_word(line, b"MOVE") {
            self.start_move(t, line.get(4..).unwrap_or_default());
        } else if is_word(line, b"HELLO") {
            let text = format!(
                "HELLO visarm {VISARM_VERSION} proto={VISARM_PROTO} pca9685=ok reset={} \
                 frame_ms={} deadman_ms={} caps=MOVE,STOP,LIMITS,TENTHS,DEADMAN",
                self.reset_cause, self.params.visarm.frame_ms, self.params.visarm.deadman_ms
            );
            self.reply(t, &text);
        } else if is_word(line, b"LIMITS") {
            let list = |v: &[u16; CHANNELS]| {
                v.iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            };
            let text = format!(
                "LIMITS speed_dps={} accel_dps2={} min={} max={}",
                list(&self.params.visarm.limits.speed_deg_per_s),
                list(&self.params.visarm.limits.accel_deg_per_s2),
                tenths_text(-LIMIT_TENTHS),
                tenths_text(LIMIT_TENTHS)
            );
            self.reply(t, &text);
        } else {
            self.reply(t, "ERR UNKNOWN_CMD");
        }
    }

    fn reply(&mut self, t: u64, text: &str) {
        self.emit_line(t, text.as_bytes(), false);
        self.block_on_tx(t);
    }

    /// `MOVE <ms> a0 .. a5`, checked in the sketch's order: busy, format, range.
    fn start_move(&mut self, t: u64, args: &[u8]) {
        if self.timed.is_some() {
            return self.reply(t, "ERR BUSY");
        }
        let mut p = 0;
        let asked = match parse_tenths(args, &mut p) {
            Some(ms10) if ms10 >= 0 && ms10 % 10 == 0 => ms10 / 10,
            _ => return self.reply(t, "ERR BAD_FORMAT"),
        };
        let asked_ms = u32::try_from(asked).unwrap_or(u32::MAX);
        let mut in_range = u64::from(asked_ms) <= self.params.visarm.max_move_ms;
        let mut to = [0; CHANNELS];
        for slot in &mut to {
            let Some(v) = parse_tenths(args, &mut p) else {
                return self.reply(t, "ERR BAD_FORMAT");
            };
            if !(-LIMIT_TENTHS..=LIMIT_TENTHS).contains(&v) {
                in_range = false;
            }
            *slot = v.clamp(-LIMIT_TENTHS, LIMIT_TENTHS);
        }
        while matches!(args.get(p), Some(b' ' | b'\t')) {
            p += 1;
        }
        if p < args.len() {
            return self.reply(t, "ERR BAD_FORMAT");
        }
        if !in_range {
            return self.reply(t, "ERR RANGE");
        }
        self.arm_motion_faults(t);
        let (duration_ms, frac) =
            plan_move(&self.params.visarm.limits, &self.tenths, &to, asked_ms);
        self.block_on_tx(t);
        let start_ns = self.blocked_until_ns.max(t);
        let reset_at_ns = if self.faults.reset_next_set {
            self.faults.reset_next_set = false;
            Some(start_ns.saturating_add(ms_to_ns(self.params.visarm.frame_ms)))
        } else {
            None
        };
        let report_done = !self.faults.drop_next_ready;
        self.faults.drop_next_ready = false;
        self.commanded = to.map(whole_deg);
        self.timed = Some(Timed {
            from: self.tenths,
            to,
            duration_ms,
            frac,
            start_ns,
            frames_done: 0,
            report_done,
            reset_at_ns,
            slowdown: if self.faults.stall {
                super::STALL_FACTOR
            } else {
                1
            },
        });
        self.reply(start_ns, &format!("MOVING {duration_ms}"));
    }

    /// Halts a `MOVE` where the interpolation is at `t` and reports it with `word`.
    fn halt(&mut self, t: u64, word: &str) {
        if let Some(m) = self.timed.take() {
            let elapsed_ms = ns_to_ms_floor(t.saturating_sub(m.start_ns));
            self.tenths = m.all_at(m.motion_ms(elapsed_ms));
        }
        self.physical = self.tenths.map(whole_deg);
        self.commanded = self.physical;
        let text = angles_line(word, &self.tenths);
        self.reply(t, &text);
    }

    /// The loop's `run_motion` at `t`: the dead-man first, then the next frame.
    pub(super) fn frame_event(&mut self, t: u64) {
        let Some(mut m) = self.timed else { return };
        let p = self.params.visarm;
        if let Some(r) = m.reset_at_ns.filter(|&r| r <= t) {
            self.tenths = m.all_at(m.motion_ms(ns_to_ms_floor(r - m.start_ns)));
            self.timed = None;
            self.reset(r, false, "brownout during MOVE (fault reset-during-set)");
            return;
        }
        if t >= self.last_line_ns.saturating_add(ms_to_ns(p.deadman_ms + 1)) {
            return self.halt(t, "DEADMAN");
        }
        m.frames_done += 1;
        let t_ms = m.motion_ms(u64::from(m.frames_done).saturating_mul(p.frame_ms));
        self.tenths = m.all_at(t_ms);
        if t_ms >= m.duration_ms {
            self.timed = None;
            self.physical = self.tenths.map(whole_deg);
            if m.report_done {
                let text = angles_line("DONE", &self.tenths);
                self.reply(t, &text);
            }
        } else {
            self.timed = Some(m);
        }
    }

    /// What `GET` prints on our firmware, tenths.
    pub fn tenths(&self) -> [i32; CHANNELS] {
        self.tenths
    }

    /// Whether this is our firmware's model.
    pub fn is_visarm(&self) -> bool {
        self.params.kind == crate::config::SimFirmware::Visarm
    }

    /// The whole degrees our firmware's angles round to (for `SET` and the probe).
    pub fn whole_pose(&self) -> ServoDeg {
        self.tenths.map(whole_deg)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::params;
    use super::*;
    use crate::config::SimFirmware;
    use crate::sim::firmware::{Fault, Faults, Scenario};

    fn ours() -> Firmware {
        let p = super::super::FirmwareParams {
            kind: SimFirmware::Visarm,
            line_capacity_bytes: 96,
            ..params()
        };
        Firmware::new(p, Faults::none(), Scenario::default(), 0)
    }

    fn ask(fw: &mut Firmware, t: u64, line: &str, until_ms: u64) -> String {
        fw.receive(t, format!("{line}\n").as_bytes());
        String::from_utf8(fw.poll(until_ms)).unwrap()
    }

    #[test]
    fn a_timed_move_plans_as_the_sketch_and_arrives_together() {
        let mut fw = ours();
        assert_eq!(fw.poll(2801), b"READY\r\n");
        let out = ask(&mut fw, 3000, "MOVE 300 40 -30.5 20 10 -10 35", 3010);
        // docs/visarm-firmware.md: the shoulder's 30.5 deg at 90 deg/s and 240 deg/s^2 sets 720 ms
        assert_eq!(
            out,
            "RAW: 'MOVE 300 40 -30.5 20 10 -10 35'\r\nMOVING 720\r\n"
        );
        let mid = fw.channel_deg_at(3360);
        assert!(mid[0] > 10.0 && mid[0] < 30.0 && mid[1] < -5.0, "{mid:?}");
        // keep-alives every 100 ms
        let mut out = String::new();
        for k in 1..8 {
            out += &ask(&mut fw, 3000 + 100 * k, "GET", 3000 + 100 * k + 20);
        }
        out += &String::from_utf8(fw.poll(3800)).unwrap();
        assert!(
            out.ends_with("DONE 40.0 -30.5 20.0 10.0 -10.0 35.0\r\n"),
            "{out}"
        );
        assert_eq!(
            fw.channel_deg_at(3800),
            [40.0, -30.5, 20.0, 10.0, -10.0, 35.0]
        );
    }

    /// Under `stall` the motion runs ten times slower than the plan it announced: no `DONE`
    /// when the host expects it (its time-out, never a success), the target reached at last.
    #[test]
    fn a_stalled_move_arrives_ten_times_late() {
        let p = super::super::FirmwareParams {
            kind: SimFirmware::Visarm,
            line_capacity_bytes: 96,
            ..params()
        };
        let mut fw = Firmware::new(p, Faults::none().with(Fault::Stall), Scenario::default(), 0);
        fw.poll(2801);
        let out = ask(&mut fw, 3000, "MOVE 300 40 -30.5 20 10 -10 35", 3010);
        assert!(out.ends_with("MOVING 720\r\n"), "{out}");
        let mut out = String::new();
        let mut done_at = None;
        for k in 1..100u64 {
            let t = 3000 + 100 * k;
            out += &ask(&mut fw, t, "GET", t + 20);
            if done_at.is_none() && out.contains("DONE ") {
                done_at = Some(t);
            }
        }
        let done_at = done_at.unwrap_or_else(|| panic!("{out}"));
        assert!((3000 + 7200..=3000 + 7300).contains(&done_at), "{done_at}");
        assert!(
            out.contains("DONE 40.0 -30.5 20.0 10.0 -10.0 35.0\r\n"),
            "{out}"
        );
    }

    #[test]
    fn stop_halts_where_the_interpolation_is_and_the_dead_man_stops_a_silent_host() {
        let mut fw = ours();
        fw.poll(2801);
        ask(&mut fw, 3000, "MOVE 2000 80 -40 0 0 0 0", 3010);
        let out = ask(&mut fw, 3200, "STOP", 3210);
        let q: Vec<f64> = out
            .lines()
            .nth(1)
            .unwrap()
            .split(' ')
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect();
        assert!(q[0] > 0.0 && q[0] < 20.0 && q[1] < 0.0, "{out}");
        assert!(out.starts_with("RAW: 'STOP'\r\nSTOPPED "), "{out}");
        assert!(!fw.is_moving_timed());
        let out = ask(&mut fw, 4000, "MOVE 3000 60 0 0 0 0 0", 4010);
        assert!(out.ends_with("MOVING 3000\r\n"), "{out}");
        let out = String::from_utf8(fw.poll(4400)).unwrap();
        assert!(out.starts_with("DEADMAN "), "{out}");
        assert!(!fw.is_moving_timed());
    }

    #[test]
    fn a_brownout_during_a_move_restarts_and_says_so() {
        let mut fw = ours();
        fw.poll(2801);
        fw.arm(Fault::ResetDuringSet);
        ask(&mut fw, 3000, "MOVE 0 30 0 0 0 0 0", 3010);
        let out = String::from_utf8(fw.poll(5000)).unwrap();
        assert_eq!(
            out, "READY\r\n",
            "the banner of the restarted sketch, no DONE"
        );
        let out = ask(&mut fw, 5000, "HELLO", 5020);
        assert!(out.contains(" reset=brown-out "), "{out}");
    }
}
