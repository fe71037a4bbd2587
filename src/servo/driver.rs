//! The servo bus: one request at a time to the original firmware over a [`Transport`].
//!
//! - Connect waits for the boot banner (the Uno resets when the port opens), falls back to `GET`
//!   if none comes, and syncs the pose with `GET`. Nothing moves on connect.
//! - [`ServoBus::move_to`] sends a gate [`Plan`] one segment at a time: echo, `COUNT=6`, `READY`
//!   no sooner than the motion allows, then a `GET` read-back that must show the segment.
//! - A reset (early or out-of-place `READY`, angles reading 0 that were not commanded), a
//!   time-out or any device error halts the bus: the pose is unknown and nothing more is sent
//!   until [`ServoBus::resume`] reads it back.
//! - [`StopHandle::request_stop`] (from any thread) takes effect between segments.
//! - With `[firmware] protocol = "detect"` (the default) connect also says `HELLO`: our
//!   firmware answers it, and then a plan goes out as one timed `MOVE` that a stop halts at once
//!   with `STOP` (`timed_step.rs`); the original answers `ERR UNKNOWN_CMD` and gets `SET`s as
//!   before.

pub use super::bus_error::{BusError, DeviceFault, HaltReason, ResetEvidence};
use super::codec::{CHANNELS, LineFramer, ServoDeg, encode_get, encode_set, parse_line};
use super::dialect::FirmwareId;
use super::gate::Plan;
use super::protocol::{Exchange, Step};
use super::timing::TimingModel;
use super::transport::Transport;
use crate::config::Protocol;
use crate::{config::Config, firmware_limit::FIRMWARE_LIMIT_DEG};

mod timed_step;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The numbers the driver needs, from the config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusSettings {
    pub timing: TimingModel,
    /// How long to wait for the boot banner after opening the port, device ms.
    pub boot_timeout_ms: u64,
    /// The firmware's receive buffer: no request may be longer, bytes.
    pub rx_buffer_bytes: usize,
    pub limit_deg: i32,
    /// Whether connect asks `HELLO` (and uses our firmware's protocol when it answers).
    pub protocol: Protocol,
    /// During a `MOVE` a keep-alive `GET` goes out this often, device ms.
    pub keepalive_ms: u64,
    /// During a `MOVE` the driver looks for a stop request this often, device ms (a frame).
    pub poll_ms: u64,
}

impl BusSettings {
    pub fn from_config(config: &Config) -> Self {
        BusSettings {
            timing: TimingModel::from_config(&config.serial),
            boot_timeout_ms: config.serial.boot_timeout_ms,
            rx_buffer_bytes: config.serial.rx_buffer_bytes,
            limit_deg: FIRMWARE_LIMIT_DEG,
            protocol: config.firmware.protocol,
            keepalive_ms: config.firmware.keepalive_ms,
            poll_ms: config.firmware.frame_ms,
        }
    }

    /// For a simulated device running at `--time-scale F`.
    pub fn with_time_scale(mut self, time_scale: f64) -> Self {
        self.timing = self.timing.with_time_scale(time_scale);
        self
    }

    /// How long connect waits for the banner, host ms (never shorter than the reply margin).
    fn boot_wait_ms(&self) -> u64 {
        self.timing
            .host_ms(self.boot_timeout_ms)
            .max(self.timing.margin_ms)
    }
}

#[derive(Debug, Clone)]
pub enum BusState {
    /// Synced: the pose is what the firmware last reported.
    Ready { pose: ServoDeg },
    /// Nothing is sent until [`ServoBus::resume`] (or a reconnect); the pose is unknown.
    Halted { reason: HaltReason },
}

/// Requests a stop from any thread; it takes effect before the next segment.
#[derive(Debug, Clone, Default)]
pub struct StopHandle(Arc<AtomicBool>);

impl StopHandle {
    pub fn request_stop(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    pub fn is_requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    /// Consumes a pending request.
    pub(crate) fn take(&self) -> bool {
        self.0.swap(false, Ordering::SeqCst)
    }
}

/// What a move did.
#[derive(Debug, Clone, PartialEq)]
pub struct MoveReport {
    /// Every `SET` line written, in order.
    pub sent: Vec<String>,
    /// The whole plan ran.
    pub completed: bool,
    /// A stop request ended it early, between segments.
    pub stopped: bool,
    /// The pose read back at the end.
    pub pose: ServoDeg,
    /// The plan's worst case from a stop request to standstill, ms (real time).
    pub worst_stop_latency_ms: u64,
    /// On our firmware, a stop that halted the move: from the driver's last look before the
    /// request to the `STOPPED` reply, device ms (an upper bound of key to halted report).
    pub stop_latency_ms: Option<u64>,
}

/// The driver of one firmware on one transport. `Send`, no global state.
pub struct ServoBus<T: Transport> {
    transport: T,
    settings: BusSettings,
    framer: LineFramer,
    state: BusState,
    last_angles: Option<[f64; CHANNELS]>,
    stop: StopHandle,
    banner_seen: bool,
    firmware: FirmwareId,
}

impl<T: Transport> ServoBus<T> {
    /// A bus over a just-opened transport, not yet synced.
    pub fn new(transport: T, settings: BusSettings) -> Self {
        ServoBus {
            transport,
            framer: LineFramer::new(settings.rx_buffer_bytes.max(256)),
            settings,
            state: BusState::Halted {
                reason: HaltReason::NotConnected,
            },
            last_angles: None,
            stop: StopHandle::default(),
            banner_seen: false,
            firmware: FirmwareId::Original,
        }
    }

    /// [`ServoBus::new`] then [`ServoBus::connect`].
    pub fn open(transport: T, settings: BusSettings) -> Result<Self, BusError> {
        let mut bus = ServoBus::new(transport, settings);
        bus.connect()?;
        Ok(bus)
    }

    /// Waits for the boot banner (or falls back to `GET` when none comes), then syncs the pose
    /// with `GET`. Sends nothing else: nothing moves.
    pub fn connect(&mut self) -> Result<ServoDeg, BusError> {
        // Bytes from before this open (a READY left in the port's buffer) are not the banner.
        self.transport
            .discard_input()
            .map_err(|e| self.halt_with(e.into()))?;
        self.framer.clear();
        let deadline = self.transport.now_ms() + self.settings.boot_wait_ms();
        self.banner_seen = false;
        while !self.banner_seen {
            let bytes = self
                .transport
                .read(deadline)
                .map_err(|e| self.halt_with(e.into()))?;
            if bytes.is_empty() {
                break; // no banner: the board did not reset on open, or it is silent
            }
            self.banner_seen = self.framer.push(&bytes).iter().any(|l| l == "READY");
        }
        let pose = self.sync()?;
        self.firmware = FirmwareId::Original;
        if self.settings.protocol == Protocol::Detect {
            self.firmware = self.hello().map_err(|e| self.halt_with(e))?;
        }
        Ok(pose)
    }

    /// Which firmware answered on connect (the original unless `HELLO` was asked and ours
    /// answered it).
    pub fn firmware(&self) -> &FirmwareId {
        &self.firmware
    }

    /// Closes and reopens the port (resetting the Uno), then connects again.
    pub fn reconnect(&mut self) -> Result<ServoDeg, BusError> {
        self.state = BusState::Halted {
            reason: HaltReason::Reconnecting,
        };
        self.transport
            .reopen()
            .map_err(|e| self.halt_with(e.into()))?;
        self.connect()
    }

    /// Leaves the halted state after the operator has looked: drains stale input, reads the
    /// pose back with `GET`.
    pub fn resume(&mut self) -> Result<ServoDeg, BusError> {
        let quiet_ms = self.settings.timing.margin_ms / 4;
        let give_up = self.transport.now_ms() + self.settings.boot_wait_ms();
        loop {
            let now = self.transport.now_ms();
            if now >= give_up {
                return Err(self.halt_with(BusError::Device(DeviceFault::KeepsSending)));
            }
            let deadline = (now + quiet_ms).min(give_up);
            if self
                .transport
                .read(deadline)
                .map_err(|e| self.halt_with(e.into()))?
                .is_empty()
            {
                break;
            }
        }
        self.framer.clear();
        self.sync()
    }

    /// Whether connect saw the boot banner (false: it fell back to `GET`).
    pub fn banner_seen(&self) -> bool {
        self.banner_seen
    }

    pub fn state(&self) -> &BusState {
        &self.state
    }

    /// The pose, when known.
    pub fn pose(&self) -> Option<ServoDeg> {
        match self.state {
            BusState::Ready { pose } => Some(pose),
            BusState::Halted { .. } => None,
        }
    }

    /// The last `ANGLES` as printed (one decimal), when known.
    pub fn last_angles(&self) -> Option<[f64; CHANNELS]> {
        self.pose().and(self.last_angles)
    }

    /// A handle to request a stop from another thread.
    pub fn stop_handle(&self) -> StopHandle {
        self.stop.clone()
    }

    pub fn request_stop(&self) {
        self.stop.request_stop();
    }

    pub fn settings(&self) -> &BusSettings {
        &self.settings
    }

    pub fn transport(&self) -> &T {
        &self.transport
    }

    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// Reads the angles with `GET` (refused while halted).
    pub fn get(&mut self) -> Result<[f64; CHANNELS], BusError> {
        self.ensure_ready()?;
        let angles = self.get_angles().map_err(|e| self.halt_with(e))?;
        self.state = BusState::Ready {
            pose: round_pose(&angles),
        };
        Ok(angles)
    }

    /// Runs a gate plan from the current pose to the end, one segment at a time, stopping
    /// between segments if a stop was requested (the request is consumed).
    pub fn move_to(&mut self, plan: &Plan) -> Result<MoveReport, BusError> {
        let mut run = self.start_move(plan)?;
        while let Progress::Segment { .. } = self.step(&mut run)? {}
        Ok(run.report)
    }

    /// Checks that `plan` starts from the current pose and returns a run to [`ServoBus::step`]
    /// through. Sends nothing.
    pub fn start_move(&mut self, plan: &Plan) -> Result<MoveRun, BusError> {
        let pose = self.ensure_ready()?;
        if plan.from() != pose {
            return Err(BusError::StalePlan {
                plan_from: plan.from(),
                pose,
            });
        }
        Ok(MoveRun {
            plan: plan.clone(),
            next: 0,
            report: MoveReport {
                sent: Vec::new(),
                completed: plan.is_empty(),
                stopped: false,
                pose,
                worst_stop_latency_ms: plan.worst_stop_latency_ms(),
                stop_latency_ms: None,
            },
        })
    }

    /// Sends the run's next segment and waits for it (echo, `COUNT=6`, `READY`, read-back), or
    /// stops there if a stop was requested. Blocks for that one segment at most.
    pub fn step(&mut self, run: &mut MoveRun) -> Result<Progress, BusError> {
        self.step_with(run, |_, _, _| {})
    }

    /// [`ServoBus::step`], telling `sending(index, of, line)` just before the segment's bytes
    /// are written (index counts from 1), so that a log can stamp the send, not the reply.
    pub fn step_with(
        &mut self,
        run: &mut MoveRun,
        sending: impl FnOnce(usize, usize, &str),
    ) -> Result<Progress, BusError> {
        if self.firmware.is_visarm() {
            return self.step_timed(run, sending);
        }
        let Some(segment) = run.plan.segments().get(run.next).cloned() else {
            run.report.completed = true;
            return Ok(Progress::Done);
        };
        if self.stop.take() {
            run.report.stopped = true;
            return Ok(Progress::Stopped);
        }
        let from = self.ensure_ready()?;
        let bytes = encode_set(&segment);
        self.check_fits(&bytes)?;
        let target = segment.servo_deg();
        let motion_ms = self
            .settings
            .timing
            .set_motion_ms(&from, &target, self.settings.limit_deg);
        run.report.sent.push(segment.line());
        sending(run.next + 1, run.plan.segments().len(), &segment.line());
        let sent_at = self.transport.now_ms();
        self.transport
            .write(&bytes)
            .map_err(|e| self.halt_with(e.into()))?;
        let mut exchange = Exchange::set(&segment, sent_at, motion_ms, &self.settings.timing);
        match self.run(&mut exchange) {
            Ok(Step::SetDone { .. }) => {}
            Ok(other) => {
                return Err(
                    self.halt_with(BusError::Device(DeviceFault::Unexpected(format!(
                        "{other:?} after '{}'",
                        segment.line()
                    )))),
                );
            }
            Err(e) => return Err(self.halt_with(e)),
        }
        let angles = self.get_angles().map_err(|e| self.halt_with(e))?;
        let read = round_pose(&angles);
        if read != target {
            let zeroed = read.iter().all(|&a| a == 0) && target.iter().any(|&a| a != 0);
            let e = if zeroed {
                BusError::Reset(ResetEvidence::AnglesZeroed {
                    line: segment.line(),
                    angles,
                })
            } else {
                BusError::Device(DeviceFault::ReadBackMismatch {
                    line: segment.line(),
                    angles,
                })
            };
            return Err(self.halt_with(e));
        }
        self.state = BusState::Ready { pose: read };
        run.report.pose = read;
        run.next += 1;
        let index = run.next;
        if index == run.plan.segments().len() {
            run.report.completed = true;
        }
        Ok(Progress::Segment {
            index,
            of: run.plan.segments().len(),
            pose: read,
            angles,
        })
    }

    fn ensure_ready(&self) -> Result<ServoDeg, BusError> {
        match &self.state {
            BusState::Ready { pose } => Ok(*pose),
            BusState::Halted { reason } => Err(BusError::Halted(reason.clone())),
        }
    }

    /// Reads what arrived while nothing was asked, waiting at most a millisecond. An idle
    /// firmware says nothing, so any line halts the bus: a `READY` is most likely the banner of
    /// a board that reset.
    pub fn check_idle(&mut self) -> Result<(), BusError> {
        self.ensure_ready()?;
        let deadline = self.transport.now_ms() + 1;
        let bytes = self
            .transport
            .read(deadline)
            .map_err(|e| self.halt_with(e.into()))?;
        let lines = self.framer.push(&bytes);
        if lines.iter().any(|l| l == "READY") {
            return Err(self.halt_with(BusError::Reset(ResetEvidence::ReadyWhileIdle)));
        }
        match lines.first() {
            Some(line) => Err(
                self.halt_with(BusError::Device(DeviceFault::Unexpected(format!(
                    "'{line}' from an idle bus"
                )))),
            ),
            None => Ok(()),
        }
    }

    /// Why the bus is halted, if it is.
    pub fn halt_reason(&self) -> Option<&HaltReason> {
        match &self.state {
            BusState::Ready { .. } => None,
            BusState::Halted { reason } => Some(reason),
        }
    }

    fn check_fits(&self, bytes: &[u8]) -> Result<(), BusError> {
        if bytes.len() > self.settings.rx_buffer_bytes {
            return Err(BusError::TooLong {
                bytes: bytes.len(),
                buffer_bytes: self.settings.rx_buffer_bytes,
            });
        }
        Ok(())
    }

    /// `GET` to sync the pose. Without a banner so far the board may still be booting: one
    /// `READY` before the echo is then its banner; if the `GET` was swallowed by the bootloader
    /// (no reply after the banner), it is asked once more. Nothing stale is left behind: the
    /// second `GET` is only sent once the first can no longer be answered.
    fn sync(&mut self) -> Result<ServoDeg, BusError> {
        let at_boot = !self.banner_seen;
        let result = match self.get_angles_with(at_boot) {
            Err(BusError::TimedOut { .. }) if self.banner_seen && at_boot => {
                self.get_angles_with(false)
            }
            other => other,
        };
        match result {
            Ok(angles) => {
                let pose = round_pose(&angles);
                self.state = BusState::Ready { pose };
                Ok(pose)
            }
            Err(e) => Err(self.halt_with(e)),
        }
    }

    fn get_angles(&mut self) -> Result<[f64; CHANNELS], BusError> {
        self.get_angles_with(false)
    }

    fn get_angles_with(&mut self, at_boot: bool) -> Result<[f64; CHANNELS], BusError> {
        let bytes = encode_get();
        self.check_fits(&bytes)?;
        let sent_at = self.transport.now_ms();
        self.transport.write(&bytes)?;
        let mut exchange = if at_boot {
            Exchange::get_at_boot(sent_at, &self.settings.timing)
        } else {
            Exchange::get(sent_at, &self.settings.timing)
        };
        let result = self.run(&mut exchange);
        if exchange.banners() > 0 {
            self.banner_seen = true;
        }
        match result? {
            Step::Angles(a) => {
                self.last_angles = Some(a);
                Ok(a)
            }
            other => Err(BusError::Device(DeviceFault::Unexpected(format!(
                "{other:?} after GET"
            )))),
        }
    }

    /// Reads until the exchange completes, fails or times out.
    fn run(&mut self, exchange: &mut Exchange) -> Result<Step, BusError> {
        loop {
            let bytes = self.transport.read(exchange.deadline_ms())?;
            let now = self.transport.now_ms();
            if bytes.is_empty() {
                match exchange.check_deadline(now) {
                    Step::Failed(f) => return Err(BusError::from(f)),
                    _ => continue,
                }
            }
            for line in self.framer.push(&bytes) {
                match exchange.feed(now, &parse_line(&line)) {
                    Step::Waiting => {}
                    Step::Failed(f) => return Err(BusError::from(f)),
                    done => return Ok(done),
                }
            }
            // A stream of bytes that never completes the request must not outlast the deadline.
            if let Step::Failed(f) = exchange.check_deadline(now) {
                return Err(BusError::from(f));
            }
        }
    }

    fn halt_with(&mut self, e: BusError) -> BusError {
        if e.halts() {
            self.state = BusState::Halted {
                reason: HaltReason::Fault(Box::new(e.clone())),
            };
        }
        e
    }
}

/// A plan being run, segment by segment.
#[derive(Debug, Clone)]
pub struct MoveRun {
    plan: Plan,
    next: usize,
    report: MoveReport,
}

impl MoveRun {
    /// What has been sent so far and where the arm is.
    pub fn report(&self) -> &MoveReport {
        &self.report
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }
}

/// What one [`ServoBus::step`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// Segment `index` of `of` (from 1) is done; the firmware reads back `angles`.
    Segment {
        index: usize,
        of: usize,
        pose: ServoDeg,
        angles: [f64; CHANNELS],
    },
    /// A stop request ended the run between segments.
    Stopped,
    /// Nothing left to send.
    Done,
}

/// The firmware prints whole tenths within ±90, so rounding to i32 cannot overflow.
fn round_pose(angles: &[f64; CHANNELS]) -> ServoDeg {
    angles.map(|a| a.round() as i32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::gate::{Gate, Target};
    use crate::servo::transport::TransportError;
    use crate::sim::firmware::{Fault, Faults, Scenario, SimLink};

    fn config() -> Config {
        crate::config::shipped()
    }

    fn link(faults: Faults) -> SimLink {
        SimLink::from_config(&config().serial, faults, Scenario::default())
    }

    fn bus(faults: Faults) -> ServoBus<SimLink> {
        ServoBus::open(link(faults), BusSettings::from_config(&config())).unwrap()
    }

    fn plan(bus: &ServoBus<SimLink>, q: [f64; 5], g: f64) -> Plan {
        Gate::from_config(&config())
            .plan(
                &Target {
                    joints_deg: q,
                    gripper_deg: Some(g),
                },
                bus.pose().as_ref(),
            )
            .unwrap()
    }

    fn assert_send<T: Send>() {}

    #[test]
    fn driver_is_send() {
        assert_send::<ServoBus<SimLink>>();
        assert_send::<ServoBus<crate::servo::SerialTransport>>();
    }

    #[test]
    fn connect_waits_for_the_banner_and_moves_nothing() {
        let bus = bus(Faults::none());
        assert!(bus.banner_seen());
        assert_eq!(bus.pose(), Some([0; 6]));
        // The sync GET, then HELLO: the original answers ERR UNKNOWN_CMD and stays itself.
        assert_eq!(bus.transport().written_lines(), &["GET", "HELLO"]);
        assert_eq!(bus.firmware(), &FirmwareId::Original);
        // Banner at 1500 + 1300 ms of simulated time; the GET right after.
        assert!(bus.transport().firmware().now_ms() >= 2800);
    }

    #[test]
    fn connect_falls_back_to_get_without_a_banner() {
        let mut l = link(Faults::none());
        let _ = l.read(3000).unwrap(); // somebody else ate the banner
        let bus = ServoBus::open(l, BusSettings::from_config(&config())).unwrap();
        assert!(!bus.banner_seen());
        assert_eq!(bus.pose(), Some([0; 6]));
    }

    /// Connect gave up waiting for the banner too early: its GET lands in the bootloader (lost)
    /// or in setup (buffered); either way one sync, and no stale reply left behind.
    #[test]
    fn a_late_banner_during_the_fallback_get_is_handled_without_stale_replies() {
        // Banner at 2800 ms; the wait for it is max(boot timeout, margin); GET deadline = margin.
        for (boot_timeout_ms, margin_ms) in [(0, 1450), (1600, 1600)] {
            let mut settings = BusSettings::from_config(&config());
            settings.boot_timeout_ms = boot_timeout_ms;
            settings.timing.margin_ms = margin_ms;
            let mut bus = ServoBus::open(link(Faults::none()), settings).unwrap();
            assert!(bus.banner_seen(), "{boot_timeout_ms}");
            assert_eq!(bus.pose(), Some([0; 6]));
            let lines = bus.transport().written_lines();
            let gets = lines.iter().filter(|l| *l == "GET").count();
            assert_eq!(lines.last().map(String::as_str), Some("HELLO"));
            // GET lost in the bootloader: asked twice; buffered in setup: asked once.
            assert_eq!(
                gets,
                if boot_timeout_ms == 0 { 2 } else { 1 },
                "{boot_timeout_ms}"
            );
            let p = plan(&bus, [5.0, 0.0, 0.0, 0.0, 0.0], 0.0);
            assert!(
                bus.move_to(&p).unwrap().completed,
                "nothing stale confuses the next request"
            );
        }
    }

    #[test]
    fn move_runs_each_segment_with_read_back_on_the_model_clock() {
        let mut bus = bus(Faults::none());
        let p = plan(&bus, [90.0, -80.0, 0.0, 0.0, -10.0], 35.0);
        let start = bus.transport_mut().now_ms();
        let report = bus.move_to(&p).unwrap();
        assert!(report.completed && !report.stopped);
        assert_eq!(report.pose, [90, -80, 0, 0, -10, 35]);
        assert_eq!(bus.pose(), Some([90, -80, 0, 0, -10, 35]));
        let sets: Vec<&String> = bus
            .transport()
            .written_lines()
            .iter()
            .filter(|l| l.starts_with("SET"))
            .collect();
        assert_eq!(sets.len(), p.segments().len());
        assert_eq!(report.sent.len(), p.segments().len());
        let gets = bus
            .transport()
            .written_lines()
            .iter()
            .filter(|l| *l == "GET")
            .count();
        assert_eq!(gets, 1 + p.segments().len());
        // Simulated time went by the modelled motion plus the bytes on the 115200-baud line
        // (a SET, its echo, COUNT, READY, a GET and its reply: about 130 bytes, 11 ms).
        let elapsed = bus.transport_mut().now_ms() - start;
        assert!(elapsed >= p.total_ms(), "{elapsed} < {}", p.total_ms());
        let serial_ms = elapsed - p.total_ms();
        assert!(
            serial_ms <= 15 * p.segments().len() as u64,
            "{serial_ms} ms of serial time over {} segments",
            p.segments().len()
        );
    }

    #[test]
    fn reset_during_set_halts_until_resume() {
        let mut bus = bus(Faults::none().with(Fault::ResetDuringSet));
        let p = plan(&bus, [20.0, 0.0, 0.0, 0.0, 0.0], 0.0);
        let e = bus.move_to(&p).unwrap_err();
        assert!(matches!(e, BusError::Reset(_)), "{e}");
        assert!(e.to_string().contains("controller reset"), "{e}");
        assert_eq!(bus.pose(), None);
        let writes = bus.transport().written_lines().len();
        assert!(matches!(bus.get(), Err(BusError::Halted(_))));
        assert!(matches!(bus.move_to(&p), Err(BusError::Halted(_))));
        assert_eq!(
            bus.transport().written_lines().len(),
            writes,
            "nothing sent while halted"
        );
        assert_eq!(bus.resume().unwrap(), [0; 6]);
        let p = plan(&bus, [20.0, 0.0, 0.0, 0.0, 0.0], 0.0);
        assert!(bus.move_to(&p).unwrap().completed);
    }

    #[test]
    fn an_early_ready_on_a_long_move_is_a_reset() {
        // The brownout comes with the first step; its banner 1.3 s later would look like the end
        // of the move, but a 1.5 s segment cannot be over before 0.9 of it.
        let mut early = bus(Faults::none().with(Fault::ResetDuringSet));
        assert_eq!(early.settings().timing.early_ready_ratio, 0.9);
        let p = plan(&early, [25.0, 25.0, 0.0, 0.0, 0.0], 0.0);
        assert!(p.segment_ms()[0] > 1500, "{:?}", p.segment_ms());
        let e = early.move_to(&p).unwrap_err();
        assert!(
            matches!(&e, BusError::Reset(ResetEvidence::EarlyReady { .. })),
            "{e}"
        );
        let gets = early
            .transport()
            .written_lines()
            .iter()
            .filter(|l| *l == "GET")
            .count();
        assert_eq!(
            gets, 1,
            "no read-back after an early READY: nothing more is sent"
        );
        // A short segment's READY cannot be told from the banner by time: the read-back catches it.
        let mut late = bus(Faults::none().with(Fault::ResetDuringSet));
        let p = plan(&late, [20.0, 0.0, 0.0, 0.0, 0.0], 0.0);
        assert!(p.segment_ms()[0] < 1300);
        let e = late.move_to(&p).unwrap_err();
        assert!(
            matches!(&e, BusError::Reset(ResetEvidence::AnglesZeroed { .. })),
            "{e}"
        );
    }

    #[test]
    fn drop_ready_and_stall_time_out_and_halt() {
        for fault in [Fault::DropReady, Fault::Stall] {
            let mut bus = bus(Faults::none().with(fault));
            let p = plan(&bus, [10.0, 0.0, 0.0, 0.0, 0.0], 0.0);
            let e = bus.move_to(&p).unwrap_err();
            assert!(matches!(e, BusError::TimedOut { .. }), "{fault}: {e}");
            assert!(e.to_string().contains("timed out"), "{e}");
            assert_eq!(bus.pose(), None);
        }
    }

    #[test]
    fn silent_and_garble_fail_connect() {
        let e = ServoBus::open(
            link(Faults::none().with(Fault::Silent)),
            BusSettings::from_config(&config()),
        )
        .err()
        .unwrap();
        assert!(matches!(e, BusError::TimedOut { .. }), "{e}");
        let e = ServoBus::open(
            link(Faults::none().with(Fault::Garble)),
            BusSettings::from_config(&config()),
        )
        .err()
        .unwrap();
        assert!(
            matches!(&e, BusError::Device(DeviceFault::Garbled(_))),
            "{e}"
        );
    }

    #[test]
    fn stop_takes_effect_between_segments() {
        /// A link that requests a stop when it hands over the first READY after a SET.
        struct StopAfterFirstReady {
            inner: SimLink,
            stop: Option<StopHandle>,
            sets: usize,
        }
        impl Transport for StopAfterFirstReady {
            fn write(&mut self, b: &[u8]) -> Result<(), TransportError> {
                if b.starts_with(b"SET") {
                    self.sets += 1;
                }
                self.inner.write(b)
            }
            fn read(&mut self, d: u64) -> Result<Vec<u8>, TransportError> {
                let bytes = self.inner.read(d)?;
                if self.sets == 1
                    && bytes.windows(5).any(|w| w == b"READY")
                    && let Some(s) = &self.stop
                {
                    s.request_stop();
                }
                Ok(bytes)
            }
            fn now_ms(&mut self) -> u64 {
                self.inner.now_ms()
            }
            fn reopen(&mut self) -> Result<(), TransportError> {
                self.inner.reopen()
            }
            fn name(&self) -> String {
                "test".into()
            }
        }
        let t = StopAfterFirstReady {
            inner: link(Faults::none()),
            stop: None,
            sets: 0,
        };
        let mut bus = ServoBus::open(t, BusSettings::from_config(&config())).unwrap();
        bus.transport_mut().stop = Some(bus.stop_handle());
        let p = Gate::from_config(&config())
            .plan(
                &Target {
                    joints_deg: [90.0, 0.0, 0.0, 0.0, 0.0],
                    gripper_deg: Some(0.0),
                },
                bus.pose().as_ref(),
            )
            .unwrap();
        assert!(p.segments().len() >= 4);
        let r = bus.move_to(&p).unwrap();
        assert!(r.stopped && !r.completed);
        assert_eq!(r.sent.len(), 1);
        assert_eq!(r.pose, p.segments()[0].servo_deg());
        assert_eq!(bus.pose(), Some(p.segments()[0].servo_deg()));
        // The stop was consumed: the rest of the way can be planned and run.
        bus.transport_mut().stop = None;
        let rest = Gate::from_config(&config())
            .plan(
                &Target {
                    joints_deg: [90.0, 0.0, 0.0, 0.0, 0.0],
                    gripper_deg: Some(0.0),
                },
                bus.pose().as_ref(),
            )
            .unwrap();
        assert!(bus.move_to(&rest).unwrap().completed);
    }

    #[test]
    fn stale_plans_are_refused_without_sending() {
        let mut bus = bus(Faults::none());
        let p = plan(&bus, [10.0, 0.0, 0.0, 0.0, 0.0], 0.0);
        bus.move_to(&p).unwrap();
        let n = bus.transport().written_lines().len();
        assert!(matches!(bus.move_to(&p), Err(BusError::StalePlan { .. })));
        assert_eq!(bus.transport().written_lines().len(), n);
    }

    #[test]
    fn reconnect_resets_the_board_and_resyncs() {
        let mut bus = bus(Faults::none());
        let p = plan(&bus, [10.0, 5.0, 0.0, 0.0, 0.0], 0.0);
        bus.move_to(&p).unwrap();
        assert_eq!(bus.pose(), Some([10, 5, 0, 0, 0, 0]));
        assert_eq!(bus.reconnect().unwrap(), [0; 6]);
        assert!(bus.banner_seen());
    }
}
