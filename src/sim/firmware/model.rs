//! The firmware model. Time is the device's own clock in ms; the caller feeds bytes with
//! [`Firmware::receive`] and collects what the firmware printed up to a time with
//! [`Firmware::poll`]. Everything happens at exact model times, so the same model runs
//! instantly on a simulated clock or against the wall clock.

use super::faults::{Fault, Faults, Scenario, ScenarioEvent, Trigger};
use super::scan::{is_c_space, scan_set};
use crate::config::Serial;
use crate::servo::codec::FIRMWARE_LIMIT_DEG;
use crate::servo::codec::{CHANNELS, ServoDeg};
use std::collections::VecDeque;

/// Motion is this many times slower than modelled under the `stall` fault.
const STALL_FACTOR: u64 = 10;

/// The numbers that describe the firmware and its board (all from the config).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FirmwareParams {
    /// One 1-degree step of one channel, ms.
    pub step_ms: u64,
    /// The UART receive buffer; bytes beyond it arriving while the sketch is busy are lost.
    pub rx_buffer_bytes: usize,
    /// Reset to sketch start (the bootloader, which swallows any input), ms.
    pub bootloader_ms: u64,
    /// Sketch start (all channels to 0) to the `READY` banner, ms.
    pub boot_banner_ms: u64,
    /// The firmware clamps every channel to ±this, deg.
    pub limit_deg: i32,
}

impl FirmwareParams {
    pub fn from_config(serial: &Serial) -> Self {
        FirmwareParams {
            step_ms: serial.step_ms,
            rx_buffer_bytes: serial.rx_buffer_bytes,
            bootloader_ms: serial.bootloader_ms,
            boot_banner_ms: serial.boot_banner_ms,
            limit_deg: FIRMWARE_LIMIT_DEG,
        }
    }
}

/// Something the device did, for logs and tests.
#[derive(Debug, Clone, PartialEq)]
pub enum DeviceEvent {
    /// A trimmed, non-empty line the sketch read (lossy UTF-8).
    Line { at_ms: u64, line: String },
    /// The board reset: `true` through the bootloader (port opened), `false` a brownout.
    Reset {
        at_ms: u64,
        bootloader: bool,
        reason: String,
    },
    /// The sketch printed its boot banner.
    Booted { at_ms: u64 },
    /// Bytes that arrived while the receive buffer was full, lost.
    Overflow { at_ms: u64, lost_bytes: usize },
    /// A scripted fault was armed.
    FaultArmed { at_ms: u64, fault: Fault },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// The bootloader runs: input is swallowed, the PCA9685 keeps its outputs.
    Bootloader { sketch_at_ms: u64 },
    /// `setup()`: channels at 0, waiting to print `READY`; input waits in the buffer.
    Setup { ready_at_ms: u64 },
    /// `loop()` reading input.
    Idle,
    /// A blocking `SET`.
    Moving(Motion),
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Motion {
    from: ServoDeg,
    to: ServoDeg,
    start_ms: u64,
    step_ms: u64,
    end_ms: u64,
    report_ready: bool,
    reset_at_ms: Option<u64>,
}

impl Motion {
    fn angles_at(&self, now_ms: u64) -> ServoDeg {
        let elapsed_steps = now_ms.saturating_sub(self.start_ms) / self.step_ms.max(1);
        let mut before = 0u64;
        let mut out = self.from;
        for (i, angle) in out.iter_mut().enumerate() {
            let delta = self.to[i].abs_diff(self.from[i]);
            if elapsed_steps >= before {
                let j = (elapsed_steps - before).min(u64::from(delta)) as i32;
                *angle = self.from[i] + (self.to[i] - self.from[i]).signum() * j;
            }
            before += u64::from(delta) + 1;
        }
        out
    }
}

/// The original firmware on an Uno with a PCA9685.
#[derive(Debug, Clone)]
pub struct Firmware {
    params: FirmwareParams,
    faults: Faults,
    pending: Vec<ScenarioEvent>,
    sets_accepted: u32,
    /// What the PCA9685 outputs when not moving.
    physical: ServoDeg,
    /// The sketch's angle array: what `GET` prints.
    commanded: ServoDeg,
    phase: Phase,
    rx: VecDeque<u8>,
    line: Vec<u8>,
    out: Vec<u8>,
    events: Vec<DeviceEvent>,
    now_ms: u64,
}

impl Firmware {
    /// Powers the board on at `now_ms` (the bootloader runs first).
    pub fn new(params: FirmwareParams, faults: Faults, scenario: Scenario, now_ms: u64) -> Self {
        let mut fw = Firmware {
            params,
            faults,
            pending: scenario.events,
            sets_accepted: 0,
            physical: [0; CHANNELS],
            commanded: [0; CHANNELS],
            phase: Phase::Idle,
            rx: VecDeque::new(),
            line: Vec::new(),
            out: Vec::new(),
            events: Vec::new(),
            now_ms,
        };
        fw.reset(now_ms, true, "power on");
        fw
    }

    /// The host opened the port: DTR resets the Uno through its bootloader.
    pub fn port_opened(&mut self, now_ms: u64) {
        self.advance(now_ms);
        self.reset(now_ms, true, "port opened (DTR)");
    }

    /// Bytes from the host arrive at `now_ms`.
    pub fn receive(&mut self, now_ms: u64, bytes: &[u8]) {
        self.advance(now_ms);
        let t = self.now_ms;
        let mut lost = 0;
        for &b in bytes {
            match self.phase {
                Phase::Bootloader { .. } => {}
                Phase::Idle if self.faults.silent => {}
                Phase::Idle => self.sketch_byte(t, b),
                Phase::Setup { .. } | Phase::Moving(_) => {
                    if self.rx.len() < self.params.rx_buffer_bytes {
                        self.rx.push_back(b);
                    } else {
                        lost += 1;
                    }
                }
            }
        }
        if lost > 0 {
            self.events.push(DeviceEvent::Overflow {
                at_ms: t,
                lost_bytes: lost,
            });
        }
    }

    /// Runs the model up to `now_ms` and returns everything printed since the last poll.
    pub fn poll(&mut self, now_ms: u64) -> Vec<u8> {
        self.advance(now_ms);
        std::mem::take(&mut self.out)
    }

    /// What happened since the last call.
    pub fn take_events(&mut self) -> Vec<DeviceEvent> {
        std::mem::take(&mut self.events)
    }

    /// The next time the model will do something on its own (print, finish a move, arm a
    /// fault), if any; input may of course come sooner.
    pub fn next_event_ms(&self) -> Option<u64> {
        let phase = match self.phase {
            Phase::Bootloader { sketch_at_ms } => Some(sketch_at_ms),
            Phase::Setup { ready_at_ms } => Some(ready_at_ms),
            Phase::Idle => None,
            Phase::Moving(m) => Some(m.reset_at_ms.unwrap_or(m.end_ms).min(m.end_ms)),
        };
        let timed = self
            .pending
            .iter()
            .filter_map(|e| match e.trigger {
                Trigger::AtMs(ms) => Some(ms),
                Trigger::OnSet(_) => None,
            })
            .min();
        match (phase, timed) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The channels' PWM angles at `now_ms` (at or after the last time the model was run to),
    /// deg: what the physics simulator should follow.
    pub fn channel_angles_at(&self, now_ms: u64) -> ServoDeg {
        match self.phase {
            Phase::Moving(m) => m.angles_at(now_ms.min(m.reset_at_ms.unwrap_or(u64::MAX))),
            _ => self.physical,
        }
    }

    /// The angles `GET` would print (the last commanded ones).
    pub fn commanded(&self) -> ServoDeg {
        self.commanded
    }

    /// Whether the sketch is blocked in a `SET` or booting.
    pub fn is_busy(&self) -> bool {
        !matches!(self.phase, Phase::Idle)
    }

    pub fn faults(&self) -> Faults {
        self.faults
    }

    /// Arms a fault now (the in-process equivalent of a script event).
    pub fn arm(&mut self, fault: Fault) {
        self.faults.arm(fault);
    }

    /// The model time processed so far, ms.
    pub fn now_ms(&self) -> u64 {
        self.now_ms
    }

    pub fn params(&self) -> &FirmwareParams {
        &self.params
    }

    fn advance(&mut self, now_ms: u64) {
        loop {
            let phase_due = match self.phase {
                Phase::Bootloader { sketch_at_ms } => Some(sketch_at_ms),
                Phase::Setup { ready_at_ms } => Some(ready_at_ms),
                Phase::Idle => None,
                Phase::Moving(m) => Some(m.reset_at_ms.unwrap_or(m.end_ms).min(m.end_ms)),
            }
            .filter(|&t| t <= now_ms);
            let timed_due = self
                .pending
                .iter()
                .enumerate()
                .filter_map(|(i, e)| match e.trigger {
                    Trigger::AtMs(ms) if ms <= now_ms => Some((ms, i)),
                    _ => None,
                })
                .min();
            match (phase_due, timed_due) {
                (_, Some((ms, i))) if phase_due.is_none_or(|p| ms <= p) => {
                    self.now_ms = self.now_ms.max(ms);
                    let e = self.pending.remove(i);
                    self.faults.arm(e.fault);
                    self.events.push(DeviceEvent::FaultArmed {
                        at_ms: ms,
                        fault: e.fault,
                    });
                }
                (Some(t), _) => {
                    self.now_ms = self.now_ms.max(t);
                    self.phase_event(t);
                }
                _ => break,
            }
        }
        self.now_ms = self.now_ms.max(now_ms);
    }

    fn phase_event(&mut self, t: u64) {
        match self.phase {
            Phase::Bootloader { .. } => self.start_sketch(t),
            Phase::Setup { .. } => {
                self.emit_line(t, b"READY", true);
                self.events.push(DeviceEvent::Booted { at_ms: t });
                self.phase = Phase::Idle;
                self.drain_rx(t);
            }
            Phase::Moving(m) => {
                if let Some(r) = m.reset_at_ms.filter(|&r| r < m.end_ms) {
                    self.physical = m.angles_at(r);
                    self.reset(r, false, "brownout during SET (fault reset-during-set)");
                } else {
                    self.physical = m.to;
                    self.phase = Phase::Idle;
                    if m.report_ready {
                        self.emit_line(t, b"READY", false);
                    }
                    self.drain_rx(t);
                }
            }
            Phase::Idle => {}
        }
    }

    fn reset(&mut self, t: u64, bootloader: bool, reason: &str) {
        self.rx.clear();
        self.line.clear();
        self.events.push(DeviceEvent::Reset {
            at_ms: t,
            bootloader,
            reason: reason.to_string(),
        });
        if bootloader {
            self.phase = Phase::Bootloader {
                sketch_at_ms: t + self.params.bootloader_ms,
            };
        } else {
            self.start_sketch(t);
        }
    }

    /// `setup()`: every channel jumps to 0, then the banner follows.
    fn start_sketch(&mut self, t: u64) {
        self.physical = [0; CHANNELS];
        self.commanded = [0; CHANNELS];
        self.phase = Phase::Setup {
            ready_at_ms: t + self.params.boot_banner_ms,
        };
    }

    fn drain_rx(&mut self, t: u64) {
        while matches!(self.phase, Phase::Idle) {
            let Some(b) = self.rx.pop_front() else { break };
            if !self.faults.silent {
                self.sketch_byte(t, b);
            }
        }
    }

    /// `loop()`: collect bytes until `\n` or `\r`; a trimmed, non-empty line is a command.
    fn sketch_byte(&mut self, t: u64, b: u8) {
        if b == b'\n' || b == b'\r' {
            let raw = std::mem::take(&mut self.line);
            let start = raw.iter().position(|&c| !is_c_space(c));
            let end = raw.iter().rposition(|&c| !is_c_space(c));
            if let (Some(s), Some(e)) = (start, end) {
                self.command(t, &raw[s..=e]);
            }
        } else {
            self.line.push(b);
        }
    }

    fn command(&mut self, t: u64, line: &[u8]) {
        self.events.push(DeviceEvent::Line {
            at_ms: t,
            line: String::from_utf8_lossy(line).into_owned(),
        });
        let mut echo = b"RAW: '".to_vec();
        echo.extend_from_slice(line);
        echo.push(b'\'');
        self.emit_line(t, &echo, false);
        if line.starts_with(b"SET") {
            let (count, values) = scan_set(line);
            self.emit_line(t, format!("COUNT={count}").as_bytes(), false);
            if count == 6 {
                self.start_set(t, values);
            } else {
                self.emit_line(t, b"ERR BAD_FORMAT", false);
            }
        } else if line.starts_with(b"GET") {
            let a = self.commanded;
            let text = format!(
                "ANGLES {:.1} {:.1} {:.1} {:.1} {:.1} {:.1}",
                f64::from(a[0]),
                f64::from(a[1]),
                f64::from(a[2]),
                f64::from(a[3]),
                f64::from(a[4]),
                f64::from(a[5])
            );
            self.emit_line(t, text.as_bytes(), false);
        } else {
            self.emit_line(t, b"ERR UNKNOWN_CMD", false);
        }
    }

    fn start_set(&mut self, t: u64, values: [i32; CHANNELS]) {
        self.sets_accepted += 1;
        let n = self.sets_accepted;
        let mut i = 0;
        while i < self.pending.len() {
            if self.pending[i].trigger == Trigger::OnSet(n) {
                let e = self.pending.remove(i);
                self.faults.arm(e.fault);
                self.events.push(DeviceEvent::FaultArmed {
                    at_ms: t,
                    fault: e.fault,
                });
            } else {
                i += 1;
            }
        }
        let limit = self.params.limit_deg;
        let to = values.map(|v| v.clamp(-limit, limit));
        self.commanded = to;
        let from = self.physical;
        let step_ms = if self.faults.stall {
            self.params.step_ms * STALL_FACTOR
        } else {
            self.params.step_ms
        };
        let steps: u64 = (0..CHANNELS)
            .map(|i| u64::from(to[i].abs_diff(from[i])) + 1)
            .sum();
        let end_ms = t + steps * step_ms;
        let reset_at_ms = if self.faults.reset_next_set {
            self.faults.reset_next_set = false;
            Some(t + step_ms)
        } else {
            None
        };
        let report_ready = !self.faults.drop_next_ready;
        self.faults.drop_next_ready = false;
        self.phase = Phase::Moving(Motion {
            from,
            to,
            start_ms: t,
            step_ms,
            end_ms,
            report_ready,
            reset_at_ms,
        });
    }

    /// Prints one line with `\r\n`. Under `silent` only boot banners get out; under `garble` a
    /// byte in the middle of every line is corrupted.
    fn emit_line(&mut self, _t: u64, line: &[u8], banner: bool) {
        if self.faults.silent && !banner {
            return;
        }
        let start = self.out.len();
        self.out.extend_from_slice(line);
        if self.faults.garble && !line.is_empty() {
            self.out[start + line.len() / 2] = 0xff;
        }
        self.out.extend_from_slice(b"\r\n");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn params() -> FirmwareParams {
        FirmwareParams {
            step_ms: 49,
            rx_buffer_bytes: 64,
            bootloader_ms: 1500,
            boot_banner_ms: 1300,
            limit_deg: 90,
        }
    }

    fn booted(faults: Faults) -> (Firmware, u64) {
        let mut fw = Firmware::new(params(), faults, Scenario::default(), 0);
        assert_eq!(fw.poll(2799), b"");
        assert_eq!(fw.poll(2800), b"READY\r\n");
        (fw, 2800)
    }

    /// Sends a line at `t` and runs the model until it is idle again; returns output and end time.
    fn exchange(fw: &mut Firmware, t: u64, line: &str) -> (String, u64) {
        fw.receive(t, format!("{line}\n").as_bytes());
        let mut now = t;
        let mut out = fw.poll(now);
        while let Some(next) = fw.next_event_ms() {
            now = next;
            out.extend(fw.poll(now));
        }
        (String::from_utf8(out).unwrap(), now)
    }

    #[test]
    fn reference_transcript_byte_for_byte() {
        let (mut fw, t) = booted(Faults::none());
        let (out, t) = exchange(&mut fw, t, "GET");
        assert_eq!(out, "RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n");
        let (out, t2) = exchange(&mut fw, t, "SET 10 0 0 0 0 0");
        assert_eq!(out, "RAW: 'SET 10 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n");
        assert_eq!(t2 - t, 16 * 49);
        let (out, t) = exchange(&mut fw, t2, "SET 1.5 2 3 4 5 6");
        assert_eq!(
            out,
            "RAW: 'SET 1.5 2 3 4 5 6'\r\nCOUNT=1\r\nERR BAD_FORMAT\r\n"
        );
        let (out, t2) = exchange(&mut fw, t, "SET 200 -200 0 0 0 0");
        assert_eq!(out, "RAW: 'SET 200 -200 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n");
        assert_eq!(t2 - t, 8624);
        let (out, t) = exchange(&mut fw, t2, "GET");
        assert_eq!(out, "RAW: 'GET'\r\nANGLES 90.0 -90.0 0.0 0.0 0.0 0.0\r\n");
        let (out, t) = exchange(&mut fw, t, "HELLO");
        assert_eq!(out, "RAW: 'HELLO'\r\nERR UNKNOWN_CMD\r\n");
        let (out, _) = exchange(&mut fw, t, "SET 0 0 0 0 0");
        assert_eq!(out, "RAW: 'SET 0 0 0 0 0'\r\nCOUNT=5\r\nERR BAD_FORMAT\r\n");
    }

    #[test]
    fn prefix_case_trim_and_extra_tokens() {
        let (mut fw, t) = booted(Faults::none());
        let (out, t) = exchange(&mut fw, t, "GETX");
        assert_eq!(out, "RAW: 'GETX'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n");
        let (out, t) = exchange(&mut fw, t, "get");
        assert_eq!(out, "RAW: 'get'\r\nERR UNKNOWN_CMD\r\n");
        let (out, t) = exchange(&mut fw, t, "  SET 10 0 0 0 0 0 0 \t");
        assert_eq!(out, "RAW: 'SET 10 0 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n");
        // \r ends a line as well, and the empty line of \r\n is ignored.
        fw.receive(t, b"GET\r\n\r\n");
        assert_eq!(
            fw.poll(t),
            b"RAW: 'GET'\r\nANGLES 10.0 0.0 0.0 0.0 0.0 0.0\r\n"
        );
        let (out, _) = exchange(&mut fw, t, "SET");
        assert_eq!(out, "RAW: 'SET'\r\nCOUNT=-1\r\nERR BAD_FORMAT\r\n");
    }

    #[test]
    fn motion_is_sequential_in_one_degree_steps() {
        let (mut fw, t) = booted(Faults::none());
        fw.receive(t, b"SET 3 -2 0 0 0 0\n");
        // Channel 0: 4 slots (0,1,2,3), then channel 1: 3 slots (0,-1,-2), then 4 slots.
        assert_eq!(fw.channel_angles_at(t), [0; 6]);
        assert_eq!(fw.channel_angles_at(t + 49), [1, 0, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(t + 3 * 49), [3, 0, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(t + 4 * 49), [3, 0, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(t + 5 * 49), [3, -1, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(t + 6 * 49), [3, -2, 0, 0, 0, 0]);
        assert!(fw.is_busy());
        assert_eq!(fw.next_event_ms(), Some(t + 11 * 49));
        assert_eq!(
            fw.poll(t + 11 * 49 - 1),
            b"RAW: 'SET 3 -2 0 0 0 0'\r\nCOUNT=6\r\n"
        );
        assert_eq!(fw.poll(t + 11 * 49), b"READY\r\n");
        assert!(!fw.is_busy());
    }

    #[test]
    fn input_waits_while_busy_and_overflow_is_lost() {
        let (mut fw, t) = booted(Faults::none());
        fw.receive(t, b"SET 90 0 0 0 0 0\n");
        // 25 GETs = 100 bytes arrive during the move: 64 bytes (16 GETs) fit the buffer.
        fw.receive(t + 10, "GET\n".repeat(25).as_bytes());
        let events = fw.take_events();
        assert!(
            events.contains(&DeviceEvent::Overflow {
                at_ms: t + 10,
                lost_bytes: 36
            }),
            "{events:?}"
        );
        let out = String::from_utf8(fw.poll(t + 96 * 49)).unwrap();
        assert_eq!(out.matches("ANGLES 90.0").count(), 16, "{out}");
        assert!(out.find("READY").unwrap() < out.find("ANGLES").unwrap());
    }

    #[test]
    fn boot_swallows_input_in_the_bootloader_and_buffers_it_in_setup() {
        let mut fw = Firmware::new(params(), Faults::none(), Scenario::default(), 0);
        fw.receive(100, b"GET\n");
        fw.receive(1600, b"GET\n");
        let out = String::from_utf8(fw.poll(3000)).unwrap();
        assert_eq!(
            out,
            "READY\r\nRAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n"
        );
        // Opening the port again resets: angles back to 0 once the sketch starts.
        let (_, t) = exchange(&mut fw, 3000, "SET 5 5 5 5 5 5");
        fw.port_opened(t);
        assert_eq!(fw.channel_angles_at(t + 1), [5; 6]);
        assert_eq!(fw.poll(t + 1500), b"");
        assert_eq!(fw.channel_angles_at(t + 1500), [0; 6]);
        assert_eq!(fw.poll(t + 2800), b"READY\r\n");
    }

    #[test]
    fn reset_during_set_stops_motion_and_prints_the_banner() {
        let (mut fw, t) = booted(Faults::none().with(Fault::ResetDuringSet));
        fw.receive(t, b"SET 40 0 0 0 0 0\n");
        let motion = 46 * 49;
        let (out, end) = {
            let mut now = t;
            let mut out = fw.poll(now);
            while let Some(n) = fw.next_event_ms() {
                now = n;
                out.extend(fw.poll(now));
            }
            (String::from_utf8(out).unwrap(), now)
        };
        assert_eq!(out, "RAW: 'SET 40 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n");
        assert_eq!(end, t + 49 + 1300);
        assert!(end < t + motion);
        assert_eq!(fw.commanded(), [0; 6]);
        let (out, t) = exchange(&mut fw, end, "GET");
        assert_eq!(out, "RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n");
        // One-shot: the next SET completes.
        let (out, t2) = exchange(&mut fw, t, "SET 1 0 0 0 0 0");
        assert!(out.ends_with("COUNT=6\r\nREADY\r\n"));
        assert_eq!(t2 - t, 7 * 49);
    }

    #[test]
    fn drop_ready_stall_garble_and_silent() {
        let (mut fw, t) = booted(Faults::none().with(Fault::DropReady));
        let (out, t2) = exchange(&mut fw, t, "SET 1 0 0 0 0 0");
        assert_eq!(out, "RAW: 'SET 1 0 0 0 0 0'\r\nCOUNT=6\r\n");
        assert_eq!(t2 - t, 7 * 49);
        assert_eq!(fw.commanded(), [1, 0, 0, 0, 0, 0]);

        let (mut fw, t) = booted(Faults::none().with(Fault::Stall));
        let (_, t2) = exchange(&mut fw, t, "SET 1 0 0 0 0 0");
        assert_eq!(t2 - t, 7 * 49 * 10);

        let (mut fw, t) = booted(Faults::none());
        fw.arm(Fault::Garble);
        fw.receive(t, b"GET\n");
        let out = fw.poll(t);
        assert_eq!(&out[..12], b"RAW: \xffGET'\r\n");
        assert!(out.ends_with(b"\r\n"));

        let (mut fw, t) = booted(Faults::none().with(Fault::Silent));
        let (out, _) = exchange(&mut fw, t, "GET");
        assert_eq!(out, "");
        assert!(
            fw.take_events()
                .iter()
                .all(|e| !matches!(e, DeviceEvent::Line { .. }))
        );
    }

    #[test]
    fn scripted_faults_fire_by_time_and_by_set_count() {
        let scenario = Scenario::from_toml(
            "[[event]]\non_set = 2\nfault = \"drop-ready\"\n[[event]]\nat_ms = 10000\nfault = \"silent\"\n",
        )
        .unwrap();
        let mut fw = Firmware::new(params(), Faults::none(), scenario, 0);
        fw.poll(2800);
        fw.receive(2800, b"SET 1 0 0 0 0 0\n");
        assert!(
            String::from_utf8(fw.poll(2800 + 343))
                .unwrap()
                .ends_with("COUNT=6\r\nREADY\r\n")
        );
        fw.receive(4000, b"SET 2 0 0 0 0 0\n");
        let out = String::from_utf8(fw.poll(9999)).unwrap();
        assert!(
            out.ends_with("COUNT=6\r\n"),
            "the 2nd SET drops its READY: {out}"
        );
        assert!(!fw.faults().silent);
        assert_eq!(fw.next_event_ms(), Some(10000));
        fw.poll(10000);
        assert!(fw.faults().silent);
        let t = 10000;
        let (out, _) = exchange(&mut fw, t, "GET");
        assert_eq!(out, "");
    }
}
