//! The firmware model. Time is the device's own clock in ms; the caller feeds bytes with
//! [`Firmware::receive`] and collects what the firmware printed up to a time with
//! [`Firmware::poll`]. Everything happens at exact model times, so the same model runs
//! instantly on a simulated clock or against the wall clock.
//!
//! The board is an Uno as docs/firmware.md describes it: bytes take 10 bit times each way on
//! the wire (8N1), the receive ring keeps one of its slots free, a print that does not fit the
//! transmit ring blocks the sketch until the wire has drained it (meanwhile input waits in the
//! receive ring, and what does not fit is lost), and a line longer than the sketch's `String`
//! can grow to in 2 KB of RAM is cut short. Inside the model time runs in nanoseconds, because
//! one byte at 115200 baud takes 87 us.

use super::faults::{Fault, Faults, Scenario, ScenarioEvent, Trigger};
use super::scan::{is_c_space, scan_set};
use crate::config::{Serial, SimFirmware};
use crate::firmware_limit::FIRMWARE_LIMIT_DEG;
use crate::servo::codec::{CHANNELS, ServoDeg};
use std::collections::VecDeque;

mod visarm;
use visarm::Timed;
pub use visarm::VisarmParams;

/// Motion is this many times slower than modelled under the `stall` fault.
const STALL_FACTOR: u64 = 10;
const NS_PER_MS: u64 = 1_000_000;
/// 8N1: a start bit, eight data bits and a stop bit per byte.
const BITS_PER_BYTE: u64 = 10;

fn ms_to_ns(ms: u64) -> u64 {
    ms.saturating_mul(NS_PER_MS)
}

fn ns_to_ms_floor(ns: u64) -> u64 {
    ns / NS_PER_MS
}

fn ns_to_ms_ceil(ns: u64) -> u64 {
    ns.div_ceil(NS_PER_MS)
}

/// The numbers that describe the firmware and its board (all from the config).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FirmwareParams {
    /// One 1-degree step of one channel, ms.
    pub step_ms: u64,
    /// The UART receive ring; it holds one byte less (a slot stays free), and bytes arriving
    /// while it is full are lost.
    pub rx_buffer_bytes: usize,
    /// The UART transmit ring; it holds one byte less, and a print that does not fit blocks.
    pub tx_buffer_bytes: usize,
    /// Serial speed both ways, baud (8N1: 10 bits a byte).
    pub baud: u32,
    /// The longest line the sketch's `String` can hold; the rest of a longer line is dropped.
    pub line_capacity_bytes: usize,
    /// Reset to sketch start (the bootloader, which swallows any input), ms.
    pub bootloader_ms: u64,
    /// Sketch start (all channels to 0) to the `READY` banner, ms.
    pub boot_banner_ms: u64,
    /// The firmware clamps every channel to ±this, deg.
    pub limit_deg: i32,
    /// Which sketch runs: the original, or ours (a superset, docs/visarm-firmware.md).
    pub kind: SimFirmware,
    /// Our firmware's own constants (unused by the original).
    pub visarm: VisarmParams,
}

impl FirmwareParams {
    pub fn from_config(serial: &Serial) -> Self {
        FirmwareParams {
            step_ms: serial.step_ms,
            rx_buffer_bytes: serial.rx_buffer_bytes,
            tx_buffer_bytes: serial.tx_buffer_bytes,
            baud: serial.baud,
            line_capacity_bytes: serial.line_capacity_bytes,
            bootloader_ms: serial.bootloader_ms,
            boot_banner_ms: serial.boot_banner_ms,
            limit_deg: FIRMWARE_LIMIT_DEG,
            kind: SimFirmware::Original,
            visarm: VisarmParams::from_config(&crate::config::Firmware::default()),
        }
    }

    /// The board running `kind`: ours keeps a line in a buffer of `[firmware].line_bytes`.
    pub fn for_firmware(
        serial: &Serial,
        kind: SimFirmware,
        firmware: &crate::config::Firmware,
    ) -> Self {
        let original = FirmwareParams::from_config(serial);
        match kind {
            SimFirmware::Original => original,
            SimFirmware::Visarm => FirmwareParams {
                line_capacity_bytes: firmware.line_bytes,
                kind,
                visarm: VisarmParams::from_config(firmware),
                ..original
            },
        }
    }

    /// How long one byte takes on the wire, ns (never 0).
    pub fn byte_ns(&self) -> u64 {
        (BITS_PER_BYTE * 1_000_000_000)
            .div_ceil(u64::from(self.baud.max(1)))
            .max(1)
    }

    /// Bytes the receive ring holds: one slot of the ring buffer always stays free.
    pub fn rx_capacity(&self) -> usize {
        self.rx_buffer_bytes.saturating_sub(1)
    }

    fn tx_capacity(&self) -> usize {
        self.tx_buffer_bytes.saturating_sub(1)
    }
}

/// Something the device did, for logs and tests.
#[derive(Debug, Clone, PartialEq)]
pub enum DeviceEvent {
    /// A trimmed line the sketch read (lossy UTF-8); empty for a line of only blanks, cut
    /// short at the line capacity.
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
    Bootloader { sketch_at_ns: u64 },
    /// `setup()`: channels at 0, waiting to print `READY`; input waits in the buffer.
    Setup { ready_at_ns: u64 },
    /// `loop()` reading input (unless blocked in a print, see `Firmware::blocked_until_ns`).
    Idle,
    /// A blocking `SET`.
    Moving(Motion),
}

impl Phase {
    /// When the phase ends on its own, ns.
    fn due_ns(&self) -> Option<u64> {
        match self {
            Phase::Bootloader { sketch_at_ns } => Some(*sketch_at_ns),
            Phase::Setup { ready_at_ns } => Some(*ready_at_ns),
            Phase::Idle => None,
            Phase::Moving(m) => Some(m.reset_at_ns.unwrap_or(m.end_ns).min(m.end_ns)),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Motion {
    from: ServoDeg,
    to: ServoDeg,
    start_ns: u64,
    step_ns: u64,
    end_ns: u64,
    report_ready: bool,
    reset_at_ns: Option<u64>,
}

impl Motion {
    fn angles_at(&self, now_ns: u64) -> ServoDeg {
        let elapsed_steps = now_ns.saturating_sub(self.start_ns) / self.step_ns.max(1);
        let mut before = 0u64;
        let mut out = self.from;
        for ((angle, &from), &to) in out.iter_mut().zip(&self.from).zip(&self.to) {
            let delta = u64::from(to.abs_diff(from));
            if elapsed_steps >= before {
                // At most 180 steps: the angles are clamped to ±90.
                let j = i32::try_from((elapsed_steps - before).min(delta)).unwrap_or(i32::MAX);
                *angle = from + (to - from).signum() * j;
            }
            before += delta + 1;
        }
        out
    }
}

/// Bytes the host wrote at once, arriving one byte time after another.
#[derive(Debug, Clone)]
struct Burst {
    /// When the first not yet arrived byte has fully arrived, ns.
    next_at_ns: u64,
    bytes: VecDeque<u8>,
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
    /// Host bytes on the wire towards the board.
    incoming: VecDeque<Burst>,
    /// When the host-to-board wire is free again, ns.
    rx_wire_free_ns: u64,
    /// The UART receive ring.
    rx: VecDeque<u8>,
    /// Lost bytes not reported yet: (first lost at, count).
    lost: Option<(u64, usize)>,
    /// The line being read (at most the line capacity).
    line: Vec<u8>,
    /// Whether bytes of the current line beyond the capacity were dropped.
    line_truncated: bool,
    /// Printed bytes still on their way out, with the time each has left the wire, ns.
    tx: VecDeque<(u8, u64)>,
    /// When the board-to-host wire is free again, ns.
    tx_wire_free_ns: u64,
    /// The sketch is stuck in a print until the transmit ring has room, ns.
    blocked_until_ns: u64,
    /// Bytes that have left the wire, not yet polled.
    out: Vec<u8>,
    events: Vec<DeviceEvent>,
    now_ns: u64,
    /// Our firmware: what its PWM holds, tenths of a degree.
    tenths: [i32; CHANNELS],
    /// Our firmware: the `MOVE` under way.
    timed: Option<Timed>,
    /// Our firmware: when the last line arrived, ns (the dead-man's clock).
    last_line_ns: u64,
    /// Our firmware: why it last started (`HELLO ... reset=`).
    reset_cause: &'static str,
}

/// What the model does next, in the order it breaks ties.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Due {
    Fault(usize),
    Phase,
    Drain,
    Arrival,
    /// Our firmware's next servo frame or dead-man halt.
    Frame,
}

impl Firmware {
    /// Powers the board on at `now_ms` (the bootloader runs first).
    pub fn new(params: FirmwareParams, faults: Faults, scenario: Scenario, now_ms: u64) -> Self {
        let now_ns = ms_to_ns(now_ms);
        let mut fw = Firmware {
            params,
            faults,
            pending: scenario.events,
            sets_accepted: 0,
            physical: [0; CHANNELS],
            commanded: [0; CHANNELS],
            phase: Phase::Idle,
            incoming: VecDeque::new(),
            rx_wire_free_ns: now_ns,
            rx: VecDeque::new(),
            lost: None,
            line: Vec::new(),
            line_truncated: false,
            tx: VecDeque::new(),
            tx_wire_free_ns: now_ns,
            blocked_until_ns: now_ns,
            out: Vec::new(),
            events: Vec::new(),
            now_ns,
            tenths: [0; CHANNELS],
            timed: None,
            last_line_ns: now_ns,
            reset_cause: "power-on",
        };
        fw.reset(now_ns, true, "power on");
        fw.reset_cause = "power-on";
        fw
    }

    /// The host opened the port: DTR resets the Uno through its bootloader.
    pub fn port_opened(&mut self, now_ms: u64) {
        let now = ms_to_ns(now_ms);
        self.advance(now);
        self.reset(now, true, "port opened (DTR)");
    }

    /// The host writes bytes at `now_ms`: they reach the board one byte time after another,
    /// after whatever it wrote before.
    pub fn receive(&mut self, now_ms: u64, bytes: &[u8]) {
        let now = ms_to_ns(now_ms);
        self.advance(now);
        if bytes.is_empty() {
            return;
        }
        let byte_ns = self.params.byte_ns();
        let start = self.rx_wire_free_ns.max(self.now_ns);
        let count = u64::try_from(bytes.len()).unwrap_or(u64::MAX);
        self.rx_wire_free_ns = start.saturating_add(count.saturating_mul(byte_ns));
        self.incoming.push_back(Burst {
            next_at_ns: start.saturating_add(byte_ns),
            bytes: bytes.iter().copied().collect(),
        });
    }

    /// Runs the model up to `now_ms` and returns everything that has left the wire since the
    /// last poll.
    pub fn poll(&mut self, now_ms: u64) -> Vec<u8> {
        self.advance(ms_to_ns(now_ms));
        std::mem::take(&mut self.out)
    }

    /// What happened since the last call.
    pub fn take_events(&mut self) -> Vec<DeviceEvent> {
        std::mem::take(&mut self.events)
    }

    /// The next time the model will do something on its own (print, finish a move, take in or
    /// send a byte, arm a fault), if any, rounded up to whole ms.
    pub fn next_event_ms(&self) -> Option<u64> {
        let sent = self.tx.front().map(|&(_, at)| at);
        [self.next_due().map(|(at, _)| at), sent]
            .into_iter()
            .flatten()
            .min()
            .map(ns_to_ms_ceil)
    }

    /// The channels' PWM angles at `now_ms` (at or after the last time the model was run to),
    /// deg: what the physics simulator should follow.
    pub fn channel_angles_at(&self, now_ms: u64) -> ServoDeg {
        if self.timed.is_some() || self.params.kind == SimFirmware::Visarm {
            return self.channel_deg_at(now_ms).map(|a| a.round() as i32);
        }
        match self.phase {
            Phase::Moving(m) => {
                m.angles_at(ms_to_ns(now_ms).min(m.reset_at_ns.unwrap_or(u64::MAX)))
            }
            _ => self.physical,
        }
    }

    /// The channels' PWM angles at `now_ms` (as [`Firmware::channel_angles_at`]), deg: our
    /// firmware holds tenths of a degree, and interpolates a `MOVE` frame by frame.
    pub fn channel_deg_at(&self, now_ms: u64) -> [f64; CHANNELS] {
        match (&self.timed, self.phase) {
            (Some(m), _) => m.deg_at(ms_to_ns(now_ms), self.params.visarm.frame_ms),
            (None, Phase::Moving(m)) => m
                .angles_at(ms_to_ns(now_ms).min(m.reset_at_ns.unwrap_or(u64::MAX)))
                .map(f64::from),
            (None, _) if self.params.kind == SimFirmware::Visarm => {
                self.tenths.map(|t| f64::from(t) / 10.0)
            }
            _ => self.physical.map(f64::from),
        }
    }

    /// Whether our firmware is running a `MOVE`.
    pub fn is_moving_timed(&self) -> bool {
        self.timed.is_some()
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
        ns_to_ms_floor(self.now_ns)
    }

    pub fn params(&self) -> &FirmwareParams {
        &self.params
    }

    /// The earliest thing due, with its time: a scripted fault, the end of the phase, the sketch
    /// free to read its receive ring again, or the next byte arriving.
    fn next_due(&self) -> Option<(u64, Due)> {
        let fault = self
            .pending
            .iter()
            .enumerate()
            .filter_map(|(i, e)| match e.trigger {
                Trigger::AtMs(ms) => Some((ms_to_ns(ms), Due::Fault(i))),
                Trigger::OnSet(_) => None,
            })
            .min();
        let phase = self.phase.due_ns().map(|t| (t, Due::Phase));
        let drain = (matches!(self.phase, Phase::Idle) && !self.rx.is_empty())
            .then(|| (self.blocked_until_ns.max(self.now_ns), Due::Drain));
        let arrival = self.incoming.front().map(|b| (b.next_at_ns, Due::Arrival));
        let frame = self
            .timed
            .as_ref()
            .filter(|_| matches!(self.phase, Phase::Idle))
            .map(|m| {
                let due = m.due_ns(&self.params.visarm, self.last_line_ns);
                (due.max(self.blocked_until_ns), Due::Frame)
            });
        [fault, phase, drain, arrival, frame]
            .into_iter()
            .flatten()
            .min()
    }

    fn advance(&mut self, to_ns: u64) {
        while let Some((at, due)) = self.next_due().filter(|&(at, _)| at <= to_ns) {
            self.now_ns = self.now_ns.max(at);
            let t = self.now_ns;
            match due {
                Due::Fault(i) => {
                    if i < self.pending.len() {
                        let e = self.pending.remove(i);
                        self.faults.arm(e.fault);
                        self.events.push(DeviceEvent::FaultArmed {
                            at_ms: ns_to_ms_floor(t),
                            fault: e.fault,
                        });
                    }
                }
                Due::Phase => self.phase_event(t),
                Due::Drain => self.drain_rx(t),
                Due::Arrival => self.arrive(t),
                Due::Frame => self.frame_event(t),
            }
        }
        self.now_ns = self.now_ns.max(to_ns);
        self.report_lost();
        self.send_until(self.now_ns);
    }

    /// Moves the bytes that have left the wire by `t` to the output.
    fn send_until(&mut self, t: u64) {
        while let Some(&(b, at)) = self.tx.front() {
            if at > t {
                break;
            }
            self.out.push(b);
            self.tx.pop_front();
        }
    }

    fn report_lost(&mut self) {
        if let Some((at_ns, lost_bytes)) = self.lost.take() {
            self.events.push(DeviceEvent::Overflow {
                at_ms: ns_to_ms_floor(at_ns),
                lost_bytes,
            });
        }
    }

    /// One byte has fully arrived at `t`.
    fn arrive(&mut self, t: u64) {
        let byte_ns = self.params.byte_ns();
        let Some(burst) = self.incoming.front_mut() else {
            return;
        };
        let byte = burst.bytes.pop_front();
        burst.next_at_ns = burst.next_at_ns.saturating_add(byte_ns);
        if burst.bytes.is_empty() {
            self.incoming.pop_front();
        }
        let Some(b) = byte else { return };
        let sketch_reads =
            matches!(self.phase, Phase::Idle) && self.blocked_until_ns <= t && self.rx.is_empty();
        match self.phase {
            Phase::Bootloader { .. } => {}
            _ if sketch_reads => {
                if !self.faults.silent {
                    self.sketch_byte(t, b);
                }
            }
            _ => {
                if self.rx.len() < self.params.rx_capacity() {
                    self.report_lost();
                    self.rx.push_back(b);
                } else {
                    let (first, n) = self.lost.unwrap_or((t, 0));
                    self.lost = Some((first, n + 1));
                }
            }
        }
    }

    fn phase_event(&mut self, t: u64) {
        match self.phase {
            Phase::Bootloader { .. } => self.start_sketch(t),
            Phase::Setup { .. } => {
                self.emit_line(t, b"READY", true);
                self.events.push(DeviceEvent::Booted {
                    at_ms: ns_to_ms_floor(t),
                });
                self.phase = Phase::Idle;
                self.block_on_tx(t);
            }
            Phase::Moving(m) => {
                if let Some(r) = m.reset_at_ns.filter(|&r| r < m.end_ns) {
                    self.physical = m.angles_at(r);
                    self.reset(r, false, "brownout during SET (fault reset-during-set)");
                } else {
                    self.physical = m.to;
                    self.tenths = m.to.map(|a| a * 10);
                    self.phase = Phase::Idle;
                    if m.report_ready {
                        self.emit_line(t, b"READY", false);
                    }
                    self.block_on_tx(t);
                }
            }
            Phase::Idle => {}
        }
    }

    fn reset(&mut self, t: u64, bootloader: bool, reason: &str) {
        // What has not left the wire by now is lost with the UART.
        self.send_until(t);
        self.tx.clear();
        self.tx_wire_free_ns = t;
        self.blocked_until_ns = t;
        self.rx.clear();
        self.report_lost();
        self.line.clear();
        self.line_truncated = false;
        self.timed = None;
        self.reset_cause = if bootloader { "external" } else { "brown-out" };
        self.events.push(DeviceEvent::Reset {
            at_ms: ns_to_ms_floor(t),
            bootloader,
            reason: reason.to_string(),
        });
        if bootloader {
            self.phase = Phase::Bootloader {
                sketch_at_ns: t.saturating_add(ms_to_ns(self.params.bootloader_ms)),
            };
        } else {
            self.start_sketch(t);
        }
    }

    /// `setup()`: every channel jumps to 0, then the banner follows.
    fn start_sketch(&mut self, t: u64) {
        self.physical = [0; CHANNELS];
        self.commanded = [0; CHANNELS];
        self.tenths = [0; CHANNELS];
        self.phase = Phase::Setup {
            ready_at_ns: t.saturating_add(ms_to_ns(self.params.boot_banner_ms)),
        };
    }

    /// The sketch reads its receive ring until it is empty or the sketch is busy again.
    fn drain_rx(&mut self, t: u64) {
        while matches!(self.phase, Phase::Idle) && self.blocked_until_ns <= t {
            let Some(b) = self.rx.pop_front() else { break };
            if !self.faults.silent {
                self.sketch_byte(t, b);
            }
        }
    }

    /// `loop()`: collect bytes until `\n` or `\r`. An empty line is ignored; any other is
    /// trimmed (so a line of only blanks is the empty command). A `String` that cannot grow
    /// keeps what it has: bytes beyond the line capacity are dropped.
    fn sketch_byte(&mut self, t: u64, b: u8) {
        if b == b'\n' || b == b'\r' {
            let raw = std::mem::take(&mut self.line);
            let truncated = std::mem::take(&mut self.line_truncated);
            if raw.is_empty() && !truncated {
                return;
            }
            let start = raw.iter().position(|&c| !is_c_space(c));
            let end = raw.iter().rposition(|&c| !is_c_space(c));
            let trimmed = match (start, end) {
                (Some(s), Some(e)) => raw.get(s..=e).unwrap_or_default(),
                _ => &[],
            };
            self.command(t, trimmed);
        } else if self.line.len() < self.params.line_capacity_bytes {
            self.line.push(b);
        } else {
            self.line_truncated = true;
        }
    }

    fn command(&mut self, t: u64, line: &[u8]) {
        self.events.push(DeviceEvent::Line {
            at_ms: ns_to_ms_floor(t),
            line: String::from_utf8_lossy(line).into_owned(),
        });
        if self.params.kind == SimFirmware::Visarm {
            return self.visarm_command(t, line);
        }
        let mut echo = b"RAW: '".to_vec();
        echo.extend_from_slice(line);
        echo.push(b'\'');
        self.emit_line(t, &echo, false);
        if line.starts_with(b"SET") {
            let (count, values) = scan_set(line);
            self.emit_line(t, format!("COUNT={count}").as_bytes(), false);
            if count == 6 {
                self.block_on_tx(t);
                let start = self.blocked_until_ns.max(t);
                self.start_set(start, values);
            } else {
                self.emit_line(t, b"ERR BAD_FORMAT", false);
                self.block_on_tx(t);
            }
        } else if line.starts_with(b"GET") {
            let [a0, a1, a2, a3, a4, a5] = self.commanded.map(f64::from);
            let text = format!("ANGLES {a0:.1} {a1:.1} {a2:.1} {a3:.1} {a4:.1} {a5:.1}");
            self.emit_line(t, text.as_bytes(), false);
            self.block_on_tx(t);
        } else {
            self.emit_line(t, b"ERR UNKNOWN_CMD", false);
            self.block_on_tx(t);
        }
    }

    /// Scripted faults due at this motion command (`on_set` counts `SET`s and `MOVE`s).
    fn arm_motion_faults(&mut self, t: u64) {
        self.sets_accepted += 1;
        let n = self.sets_accepted;
        let (now, later): (Vec<ScenarioEvent>, Vec<ScenarioEvent>) =
            std::mem::take(&mut self.pending)
                .into_iter()
                .partition(|e| e.trigger == Trigger::OnSet(n));
        self.pending = later;
        for e in now {
            self.faults.arm(e.fault);
            self.events.push(DeviceEvent::FaultArmed {
                at_ms: ns_to_ms_floor(t),
                fault: e.fault,
            });
        }
    }

    fn start_set(&mut self, t: u64, values: [i32; CHANNELS]) {
        self.arm_motion_faults(t);
        let limit = self.params.limit_deg;
        let to = values.map(|v| v.clamp(-limit, limit));
        self.commanded = to;
        let from = self.physical;
        let step_ms = if self.faults.stall {
            self.params.step_ms * STALL_FACTOR
        } else {
            self.params.step_ms
        };
        let step_ns = ms_to_ns(step_ms);
        let steps: u64 = from
            .iter()
            .zip(&to)
            .map(|(a, b)| u64::from(b.abs_diff(*a)) + 1)
            .sum();
        let end_ns = t.saturating_add(steps.saturating_mul(step_ns));
        let reset_at_ns = if self.faults.reset_next_set {
            self.faults.reset_next_set = false;
            Some(t.saturating_add(step_ns))
        } else {
            None
        };
        let report_ready = !self.faults.drop_next_ready;
        self.faults.drop_next_ready = false;
        self.phase = Phase::Moving(Motion {
            from,
            to,
            start_ns: t,
            step_ns,
            end_ns,
            report_ready,
            reset_at_ns,
        });
    }

    /// A print waits while the transmit ring is full: the sketch goes on once all but what the
    /// ring holds has left the wire.
    fn block_on_tx(&mut self, t: u64) {
        let cap = self.params.tx_capacity();
        let waiting = self.tx.len();
        self.blocked_until_ns = match waiting.checked_sub(cap + 1) {
            Some(i) => self.tx.get(i).map_or(t, |&(_, at)| at.max(t)),
            None => t,
        };
    }

    /// Prints one line with `\r\n` onto the wire. Under `silent` only boot banners get out;
    /// under `garble` a byte in the middle of every line is corrupted.
    fn emit_line(&mut self, t: u64, line: &[u8], banner: bool) {
        if self.faults.silent && !banner {
            return;
        }
        let mut bytes = line.to_vec();
        if self.faults.garble
            && let Some(b) = bytes.get_mut(line.len() / 2)
        {
            *b = 0xff;
        }
        bytes.extend_from_slice(b"\r\n");
        self.send_until(t);
        let byte_ns = self.params.byte_ns();
        for b in bytes {
            let at = self.tx_wire_free_ns.max(t).saturating_add(byte_ns);
            self.tx_wire_free_ns = at;
            self.tx.push_back((b, at));
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    pub(crate) fn params() -> FirmwareParams {
        FirmwareParams {
            step_ms: 49,
            rx_buffer_bytes: 64,
            tx_buffer_bytes: 64,
            baud: 115_200,
            line_capacity_bytes: 1024,
            bootloader_ms: 1500,
            boot_banner_ms: 1300,
            limit_deg: 90,
            kind: SimFirmware::Original,
            visarm: VisarmParams::from_config(&crate::config::Firmware::default()),
        }
    }

    /// 10 bits at 115200 baud, rounded up to whole ns.
    const BYTE_NS: u64 = 86_806;

    /// The first whole ms at which `bytes` bytes on the wire plus `motion_ms` after `t_ms` are over.
    fn done_ms(t_ms: u64, bytes: u64, motion_ms: u64) -> u64 {
        (t_ms * NS_PER_MS + bytes * BYTE_NS + motion_ms * NS_PER_MS).div_ceil(NS_PER_MS)
    }

    fn booted(faults: Faults) -> (Firmware, u64) {
        let mut fw = Firmware::new(params(), faults, Scenario::default(), 0);
        assert_eq!(fw.poll(2800), b"");
        assert_eq!(fw.poll(2801), b"READY\r\n");
        (fw, 2801)
    }

    /// Runs the model until it has nothing more to do; returns the output and the end time.
    fn run_out(fw: &mut Firmware, t: u64) -> (String, u64) {
        let mut now = t;
        let mut out = fw.poll(now);
        while let Some(next) = fw.next_event_ms() {
            now = next;
            out.extend(fw.poll(now));
        }
        (String::from_utf8(out).unwrap(), now)
    }

    /// Sends a line at `t` and runs the model until it is idle again; returns output and end time.
    fn exchange(fw: &mut Firmware, t: u64, line: &str) -> (String, u64) {
        fw.receive(t, format!("{line}\n").as_bytes());
        run_out(fw, t)
    }

    #[test]
    fn reference_transcript_byte_for_byte() {
        let (mut fw, t) = booted(Faults::none());
        let (out, t) = exchange(&mut fw, t, "GET");
        assert_eq!(out, "RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n");
        let (out, t2) = exchange(&mut fw, t, "SET 10 0 0 0 0 0");
        assert_eq!(out, "RAW: 'SET 10 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n");
        // The line's 17 bytes in, 16 steps, the 7 bytes of READY out.
        assert_eq!(t2, done_ms(t, 17 + 7, 16 * 49));
        let (out, t) = exchange(&mut fw, t2, "SET 1.5 2 3 4 5 6");
        assert_eq!(
            out,
            "RAW: 'SET 1.5 2 3 4 5 6'\r\nCOUNT=1\r\nERR BAD_FORMAT\r\n"
        );
        let (out, t2) = exchange(&mut fw, t, "SET 200 -200 0 0 0 0");
        assert_eq!(out, "RAW: 'SET 200 -200 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n");
        assert_eq!(t2, done_ms(t, 21 + 7, 8624));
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
        let (out, t) = run_out(&mut fw, t);
        assert_eq!(out, "RAW: 'GET'\r\nANGLES 10.0 0.0 0.0 0.0 0.0 0.0\r\n");
        let (out, _) = exchange(&mut fw, t, "SET");
        assert_eq!(out, "RAW: 'SET'\r\nCOUNT=-1\r\nERR BAD_FORMAT\r\n");
    }

    #[test]
    fn a_line_of_only_blanks_is_echoed_empty_and_unknown() {
        // The emptiness test comes before trimming: only a truly empty line is ignored.
        let (mut fw, t) = booted(Faults::none());
        let (out, t) = exchange(&mut fw, t, " \t  ");
        assert_eq!(out, "RAW: ''\r\nERR UNKNOWN_CMD\r\n");
        assert!(
            fw.take_events()
                .iter()
                .any(|e| matches!(e, DeviceEvent::Line { line, .. } if line.is_empty()))
        );
        fw.receive(t, b"\n\r\n\r");
        assert_eq!(run_out(&mut fw, t).0, "");
    }

    #[test]
    fn motion_is_sequential_in_one_degree_steps() {
        let (mut fw, t) = booted(Faults::none());
        fw.receive(t, b"SET 3 -2 0 0 0 0\n");
        // The move starts when the 17th byte is in: between t + 1 and t + 2 ms.
        let mut out = fw.poll(t + 2);
        let step = |k: u64| done_ms(t, 17, k * 49);
        // Channel 0: 4 slots (0,1,2,3), then channel 1: 3 slots (0,-1,-2), then 4 slots.
        assert_eq!(fw.channel_angles_at(t + 2), [0; 6]);
        assert_eq!(fw.channel_angles_at(step(1) - 1), [0; 6]);
        assert_eq!(fw.channel_angles_at(step(1)), [1, 0, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(step(3)), [3, 0, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(step(4)), [3, 0, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(step(5)), [3, -1, 0, 0, 0, 0]);
        assert_eq!(fw.channel_angles_at(step(6)), [3, -2, 0, 0, 0, 0]);
        assert!(fw.is_busy());
        out.extend(fw.poll(step(11) - 1));
        assert_eq!(out, b"RAW: 'SET 3 -2 0 0 0 0'\r\nCOUNT=6\r\n");
        assert_eq!(fw.next_event_ms(), Some(step(11)));
        let mut ready = fw.poll(step(11));
        assert!(!fw.is_busy(), "the move is over");
        ready.extend(fw.poll(done_ms(t, 17 + 7, 11 * 49)));
        assert_eq!(ready, b"READY\r\n");
    }

    #[test]
    fn bytes_take_ten_bit_times_each_way() {
        let (mut fw, t) = booted(Faults::none());
        fw.receive(t, b"GET\n");
        // 4 bytes in, then 44 out: 48 byte times of 86.8 us, 4.17 ms in all.
        let reply = b"RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n";
        let by_4ms = (4 * NS_PER_MS / BYTE_NS - 4) as usize;
        assert_eq!(fw.poll(t + 4), reply[..by_4ms]);
        assert_eq!(fw.poll(t + 5), reply[by_4ms..]);
    }

    #[test]
    fn input_waits_while_busy_in_a_ring_that_holds_63_bytes() {
        let (mut fw, t) = booted(Faults::none());
        fw.receive(t, b"SET 90 0 0 0 0 0\n");
        // 25 GETs = 100 bytes arrive during the move: 63 bytes (15 GETs and a `GET` without its
        // newline) fit the ring, one slot of its 64 stays free.
        fw.receive(t + 10, "GET\n".repeat(25).as_bytes());
        let out = String::from_utf8(fw.poll(t + 100 * 49)).unwrap();
        let lost: usize = fw
            .take_events()
            .iter()
            .filter_map(|e| match e {
                DeviceEvent::Overflow { lost_bytes, .. } => Some(*lost_bytes),
                _ => None,
            })
            .sum();
        assert_eq!(lost, 37);
        assert_eq!(out.matches("ANGLES 90.0").count(), 15, "{out}");
        assert!(out.find("READY").unwrap() < out.find("ANGLES").unwrap());
    }

    #[test]
    fn a_host_that_floods_commands_loses_some_a_paced_one_none() {
        // Each GET is 4 bytes in and 44 out: the replies cannot keep up with the requests, the
        // sketch blocks in its prints while the requests pile up in the ring and overflow.
        let (mut fw, t) = booted(Faults::none());
        fw.receive(t, "GET\n".repeat(100).as_bytes());
        let (out, t) = run_out(&mut fw, t);
        let flooded = out.matches("ANGLES").count();
        assert!((1..100).contains(&flooded), "{flooded} replies");
        assert!(
            fw.take_events()
                .iter()
                .any(|e| matches!(e, DeviceEvent::Overflow { .. }))
        );
        // One GET every 5 ms, longer than a reply takes: every one is answered.
        let (mut fw, mut now) = booted(Faults::none());
        now = now.max(t);
        let mut out = Vec::new();
        for _ in 0..100 {
            fw.receive(now, b"GET\n");
            now += 5;
            out.extend(fw.poll(now));
        }
        let out = String::from_utf8(out).unwrap();
        assert_eq!(out.matches("ANGLES").count(), 100);
        assert!(
            fw.take_events()
                .iter()
                .all(|e| !matches!(e, DeviceEvent::Overflow { .. }))
        );
    }

    #[test]
    fn a_line_longer_than_the_string_can_grow_is_cut_short() {
        let (mut fw, t) = booted(Faults::none());
        let capacity = params().line_capacity_bytes;
        let long = format!("GET{}", "x".repeat(100_000));
        let (out, _) = exchange(&mut fw, t, &long);
        let echo = format!("RAW: '{}'\r\n", long.get(..capacity).unwrap());
        assert_eq!(out, format!("{echo}ANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n"));
        let line = fw.take_events().into_iter().find_map(|e| match e {
            DeviceEvent::Line { line, .. } => Some(line),
            _ => None,
        });
        assert_eq!(line.map(|l| l.len()), Some(capacity));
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
        assert_eq!(fw.poll(t + 2801), b"READY\r\n");
    }

    #[test]
    fn a_reset_loses_what_was_still_to_be_sent() {
        let (mut fw, t) = booted(Faults::none());
        fw.receive(t, b"GET\n");
        let partial = fw.poll(t + 2);
        fw.port_opened(t + 2);
        let (after, _) = run_out(&mut fw, t + 2);
        assert!(!partial.is_empty() && partial.len() < 44, "{partial:?}");
        assert_eq!(after, "READY\r\n", "only the new banner follows");
    }

    #[test]
    fn reset_during_set_stops_motion_and_prints_the_banner() {
        let (mut fw, t) = booted(Faults::none().with(Fault::ResetDuringSet));
        fw.receive(t, b"SET 40 0 0 0 0 0\n");
        let motion = 46 * 49;
        let (out, end) = run_out(&mut fw, t);
        assert_eq!(out, "RAW: 'SET 40 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n");
        assert_eq!(end, done_ms(t, 17 + 7, 49 + 1300));
        assert!(end < t + motion);
        assert_eq!(fw.commanded(), [0; 6]);
        let (out, t) = exchange(&mut fw, end, "GET");
        assert_eq!(out, "RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n");
        // One-shot: the next SET completes.
        let (out, t2) = exchange(&mut fw, t, "SET 1 0 0 0 0 0");
        assert!(out.ends_with("COUNT=6\r\nREADY\r\n"));
        assert_eq!(t2, done_ms(t, 16 + 7, 7 * 49));
    }

    #[test]
    fn drop_ready_stall_garble_and_silent() {
        let (mut fw, t) = booted(Faults::none().with(Fault::DropReady));
        let (out, t2) = exchange(&mut fw, t, "SET 1 0 0 0 0 0");
        assert_eq!(out, "RAW: 'SET 1 0 0 0 0 0'\r\nCOUNT=6\r\n");
        assert_eq!(t2, done_ms(t, 16, 7 * 49));
        assert_eq!(fw.commanded(), [1, 0, 0, 0, 0, 0]);

        let (mut fw, t) = booted(Faults::none().with(Fault::Stall));
        let (_, t2) = exchange(&mut fw, t, "SET 1 0 0 0 0 0");
        assert_eq!(t2, done_ms(t, 16 + 7, 7 * 49 * 10));

        let (mut fw, t) = booted(Faults::none());
        fw.arm(Fault::Garble);
        fw.receive(t, b"GET\n");
        let out = fw.poll(t + 10);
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
        fw.poll(2801);
        fw.receive(2801, b"SET 1 0 0 0 0 0\n");
        assert!(
            String::from_utf8(fw.poll(done_ms(2801, 16 + 7, 343)))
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
