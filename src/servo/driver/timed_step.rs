//! The driver's side of our firmware (docs/visarm-firmware.md): `HELLO` on connect, and a plan
//! sent as one timed `MOVE` whose `DONE` ends it. While it moves the driver keeps the
//! firmware's dead-man fed with `GET` and looks for a stop request every frame; a request
//! sends `STOP`, and the `STOPPED` reply says where the arm halted.

use super::{BusError, BusState, DeviceFault, MoveRun, Progress, ResetEvidence, ServoBus};
use crate::servo::codec::{CHANNELS, Reply, encode_get, parse_line};
use crate::servo::dialect::{
    FirmwareId, HELLO_LINE, MoveCommand, STOP_LINE, VisarmReply, parse_visarm_line,
};
use crate::servo::transport::Transport;

/// How a move ended.
enum End {
    Done([f64; CHANNELS]),
    Stopped([f64; CHANNELS]),
}

/// What the firmware's `DONE` may differ from the asked targets by, deg (it prints tenths).
const DONE_TOLERANCE_DEG: f64 = 0.051;

fn line_bytes(line: &str) -> Vec<u8> {
    let mut b = line.as_bytes().to_vec();
    b.push(b'\n');
    b
}

fn round_tenths(a: &[f64; CHANNELS]) -> [i32; CHANNELS] {
    a.map(|x| (x * 10.0).round() as i32)
}

impl<T: Transport> ServoBus<T> {
    /// Says `HELLO`: ours answers who it is, the original `ERR UNKNOWN_CMD`.
    pub(super) fn hello(&mut self) -> Result<FirmwareId, BusError> {
        let bytes = line_bytes(HELLO_LINE);
        self.check_fits(&bytes)?;
        let sent_at = self.transport.now_ms();
        self.transport.write(&bytes)?;
        let deadline = sent_at + self.settings.timing.reply_deadline_ms();
        let mut echoed = false;
        loop {
            let bytes = self.transport.read(deadline)?;
            let now = self.transport.now_ms();
            for line in self.framer.push(&bytes) {
                if echoed && let Some(VisarmReply::Hello(id)) = parse_visarm_line(&line) {
                    return Ok(id);
                }
                match parse_line(&line) {
                    Reply::Raw(l) if !echoed && l == HELLO_LINE => echoed = true,
                    Reply::ErrUnknownCmd if echoed => return Ok(FirmwareId::Original),
                    Reply::Ready => {
                        return Err(BusError::Reset(ResetEvidence::ReadyOutOfPlace {
                            waiting_for: "the reply to HELLO",
                        }));
                    }
                    Reply::Garbled(l) => return Err(BusError::Device(DeviceFault::Garbled(l))),
                    other => {
                        return Err(BusError::Device(DeviceFault::Unexpected(format!(
                            "{other:?} after HELLO"
                        ))));
                    }
                }
            }
            if now >= deadline {
                return Err(BusError::TimedOut {
                    waiting_for: if echoed {
                        "the reply to HELLO"
                    } else {
                        "the echo of HELLO"
                    },
                    after_ms: now.saturating_sub(sent_at),
                });
            }
        }
    }

    /// Runs the whole plan as one `MOVE` (our firmware), or stops before it if a stop was
    /// requested. A second call after the move reports it done.
    pub(super) fn step_timed(
        &mut self,
        run: &mut MoveRun,
        sending: impl FnOnce(usize, usize, &str),
    ) -> Result<Progress, BusError> {
        let cmd = *run.plan.timed();
        let here = self.last_angles.as_ref().map(round_tenths);
        if run.next > 0 || here == Some(cmd.tenths()) {
            run.next = 1;
            run.report.completed = true;
            return Ok(Progress::Done);
        }
        run.report.completed = false;
        if self.stop.take() {
            run.report.stopped = true;
            return Ok(Progress::Stopped);
        }
        self.ensure_ready()?;
        let line = cmd.line();
        let bytes = line_bytes(&line);
        self.check_fits(&bytes)?;
        run.report.sent.push(line.clone());
        sending(1, 1, &line);
        let sent_at = self.transport.now_ms();
        self.transport
            .write(&bytes)
            .map_err(|e| self.halt_with(e.into()))?;
        let (end, latency) = self
            .await_timed(&cmd, &line, sent_at)
            .map_err(|e| self.halt_with(e))?;
        run.next = 1;
        match end {
            End::Done(angles) => {
                let off = angles
                    .iter()
                    .zip(cmd.deg())
                    .any(|(a, t)| (a - t).abs() > DONE_TOLERANCE_DEG);
                if off {
                    return Err(
                        self.halt_with(BusError::Device(DeviceFault::ReadBackMismatch {
                            line,
                            angles,
                        })),
                    );
                }
                let pose = self.settle_at(angles);
                run.report.pose = pose;
                run.report.completed = true;
                Ok(Progress::Segment {
                    index: 1,
                    of: 1,
                    pose,
                    angles,
                })
            }
            End::Stopped(angles) => {
                run.report.pose = self.settle_at(angles);
                run.report.stopped = true;
                run.report.stop_latency_ms = latency;
                Ok(Progress::Stopped)
            }
        }
    }

    /// The firmware reported `angles`: that is the pose now.
    fn settle_at(&mut self, angles: [f64; CHANNELS]) -> crate::servo::ServoDeg {
        let pose = angles.map(|a| a.round() as i32);
        self.last_angles = Some(angles);
        self.state = BusState::Ready { pose };
        pose
    }

    /// Reads until the move ends and every keep-alive and `STOP` has been answered.
    fn await_timed(
        &mut self,
        cmd: &MoveCommand,
        line: &str,
        sent_at: u64,
    ) -> Result<(End, Option<u64>), BusError> {
        let timing = self.settings.timing;
        let keepalive = timing.host_ms(self.settings.keepalive_ms).max(1);
        let poll = timing.host_ms(self.settings.poll_ms).max(1);
        let mut deadline = sent_at + timing.reply_deadline_ms();
        let mut echoed = false;
        let mut moving = false;
        let mut next_keepalive = u64::MAX;
        let mut gets_out = 0usize;
        // When the driver last looked for a stop request before it sent STOP: the request
        // came after it.
        let mut stop_bound: Option<u64> = None;
        let mut stop_answered = false;
        let mut latency = None;
        let mut end: Option<End> = None;
        let mut last_look = sent_at;
        let waiting_for = |echoed: bool, moving: bool| match (echoed, moving) {
            (false, _) => "the echo of MOVE",
            (true, false) => "MOVING after MOVE",
            (true, true) => "DONE at the end of the move",
        };
        loop {
            let now = self.transport.now_ms();
            if end.is_none() && stop_bound.is_none() && self.stop.take() {
                self.transport.write(&line_bytes(STOP_LINE))?;
                stop_bound = Some(last_look);
            }
            last_look = now;
            if end.is_none() && stop_bound.is_none() && moving && now >= next_keepalive {
                self.transport.write(&encode_get())?;
                gets_out += 1;
                next_keepalive = now + keepalive;
            }
            if end.is_some() && gets_out == 0 && (stop_bound.is_none() || stop_answered) {
                if let Some(End::Done(a)) = end {
                    self.last_angles = Some(a);
                }
                return end.map(|e| (e, latency)).ok_or(BusError::TimedOut {
                    waiting_for: "DONE at the end of the move",
                    after_ms: 0,
                });
            }
            if now >= deadline {
                return Err(BusError::TimedOut {
                    waiting_for: waiting_for(echoed, moving),
                    after_ms: now.saturating_sub(sent_at),
                });
            }
            // Always a little later than now: a jumping clock only moves on a read that waits.
            let wake = (now + poll).min(next_keepalive).min(deadline).max(now + 1);
            let bytes = self.transport.read(wake)?;
            let now = self.transport.now_ms();
            for l in self.framer.push(&bytes) {
                if let Some(reply) = parse_visarm_line(&l) {
                    match reply {
                        VisarmReply::Moving(ms) if echoed && !moving => {
                            if ms < cmd.ms() {
                                return Err(BusError::Device(DeviceFault::Unexpected(format!(
                                    "MOVING {ms} for '{line}': shorter than asked"
                                ))));
                            }
                            moving = true;
                            deadline = sent_at + timing.host_ms(ms) + timing.margin_ms;
                            next_keepalive = now + keepalive;
                        }
                        VisarmReply::Done(a) if moving && end.is_none() => end = Some(End::Done(a)),
                        VisarmReply::Stopped(a) if stop_bound.is_some() && !stop_answered => {
                            stop_answered = true;
                            latency = stop_bound.map(|b| now.saturating_sub(b));
                            if end.is_none() {
                                end = Some(End::Stopped(a));
                            }
                        }
                        VisarmReply::Deadman(angles) => {
                            return Err(BusError::Device(DeviceFault::DeadMan { angles }));
                        }
                        VisarmReply::ErrBusy => {
                            return Err(BusError::Device(DeviceFault::Refused(format!(
                                "ERR BUSY for '{line}'"
                            ))));
                        }
                        VisarmReply::ErrRange => {
                            return Err(BusError::Device(DeviceFault::Refused(format!(
                                "ERR RANGE for '{line}'"
                            ))));
                        }
                        other => {
                            return Err(BusError::Device(DeviceFault::Unexpected(format!(
                                "{other:?} while waiting for {}",
                                waiting_for(echoed, moving)
                            ))));
                        }
                    }
                    continue;
                }
                match parse_line(&l) {
                    Reply::Raw(r) if !echoed && r == line => echoed = true,
                    Reply::Raw(r) if echoed && (r == "GET" || r == STOP_LINE) => {}
                    Reply::Angles(a) if gets_out > 0 => {
                        gets_out -= 1;
                        self.last_angles = Some(a);
                    }
                    Reply::Ready => {
                        return Err(BusError::Reset(ResetEvidence::ReadyOutOfPlace {
                            waiting_for: waiting_for(echoed, moving),
                        }));
                    }
                    Reply::Garbled(g) => return Err(BusError::Device(DeviceFault::Garbled(g))),
                    Reply::ErrBadFormat | Reply::ErrUnknownCmd => {
                        return Err(BusError::Device(DeviceFault::Refused(format!(
                            "{l} for '{line}'"
                        ))));
                    }
                    other => {
                        return Err(BusError::Device(DeviceFault::Unexpected(format!(
                            "{other:?} while waiting for {}",
                            waiting_for(echoed, moving)
                        ))));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{BusSettings, StopHandle};
    use super::*;
    use crate::config::{Config, SimFirmware};
    use crate::servo::gate::{Gate, Target};
    use crate::servo::timed::fastest_s;
    use crate::servo::transport::TransportError;
    use crate::sim::firmware::{Fault, Faults, FirmwareParams, Scenario, SimLink};

    fn config() -> Config {
        crate::config::shipped()
    }

    fn link(kind: SimFirmware, faults: Faults) -> SimLink {
        let c = config();
        SimLink::new(
            FirmwareParams::for_firmware(&c.serial, kind, &c.firmware),
            faults,
            Scenario::default(),
            c.serial.reopen_pause_ms,
        )
    }

    /// The shipped settings: `HELLO` on connect (`protocol = "detect"`).
    fn detect() -> BusSettings {
        BusSettings::from_config(&config())
    }

    fn target(q: [f64; 5], g: f64) -> Target {
        Target {
            joints_deg: q,
            gripper_deg: Some(g),
        }
    }

    #[test]
    fn the_original_answers_hello_with_unknown_cmd_and_keeps_its_sets() {
        let mut bus =
            ServoBus::open(link(SimFirmware::Original, Faults::none()), detect()).unwrap();
        assert_eq!(bus.firmware(), &FirmwareId::Original);
        assert_eq!(bus.transport().written_lines(), &["GET", "HELLO"]);
        let plan = Gate::from_config(&config())
            .plan(
                &target([30.0, 0.0, 0.0, 0.0, 0.0], 0.0),
                bus.pose().as_ref(),
            )
            .unwrap();
        assert!(bus.move_to(&plan).unwrap().completed);
        let lines = bus.transport().written_lines();
        assert!(
            lines[2..]
                .iter()
                .all(|l| l == "GET" || l.starts_with("SET ")),
            "{lines:?}"
        );
        assert_eq!(lines.iter().filter(|l| l.starts_with("SET")).count(), 2);
    }

    #[test]
    fn ours_gets_one_timed_move_in_tenths_fed_by_keep_alives() {
        let c = config();
        let mut bus = ServoBus::open(link(SimFirmware::Visarm, Faults::none()), detect()).unwrap();
        assert_eq!(bus.firmware().to_string(), "visarm 0.1.0");
        let gate = Gate::from_config(&c);
        let q = [40.0, -20.0, 30.5, 10.0, 0.0];
        let plan = gate.plan(&target(q, 10.0), bus.pose().as_ref()).unwrap();
        assert!(
            plan.segments().len() > 1,
            "the original would need segments"
        );
        let start = bus.transport_mut().now_ms();
        let report = bus.move_to(&plan).unwrap();
        let took = bus.transport_mut().now_ms() - start;
        assert!(report.completed && !report.stopped);
        assert_eq!(report.sent, vec![plan.timed().line()]);
        let angles = bus.last_angles().unwrap();
        assert_eq!(angles, plan.timed().deg());
        let lines = bus.transport().written_lines().to_vec();
        let moves: Vec<&String> = lines.iter().filter(|l| l.starts_with("MOVE")).collect();
        assert_eq!(moves.len(), 1);
        assert!(lines.iter().all(|l| !l.starts_with("SET")));
        let gets = lines.iter().filter(|l| *l == "GET").count();
        assert!(
            gets as u64 >= took / 100 - 1,
            "{gets} keep-alives over {took} ms"
        );
        // On the bytes the device received: no channel asked to move faster than allowed.
        let ms: f64 = moves[0].split(' ').nth(1).unwrap().parse().unwrap();
        for (ch, t) in plan.timed().deg().iter().enumerate() {
            let need = fastest_s(
                t.abs(),
                f64::from(c.firmware.speed_deg_per_s[ch]),
                f64::from(c.firmware.accel_deg_per_s2[ch]),
            );
            assert!(ms >= need * 1000.0, "channel {ch}: {ms} ms < {need} s");
        }
        // Much quicker than the same move as SETs.
        assert!(
            took * 4 < plan.total_ms(),
            "{took} ms vs {} ms",
            plan.total_ms()
        );
    }

    /// A link that requests a stop once the device's clock passes `at_ms` after a MOVE went out.
    struct StopAt {
        inner: SimLink,
        stop: Option<StopHandle>,
        at_ms: u64,
        moved_at: Option<u64>,
    }

    impl Transport for StopAt {
        fn write(&mut self, b: &[u8]) -> Result<(), TransportError> {
            if b.starts_with(b"MOVE") {
                self.moved_at = Some(self.inner.now_ms());
            }
            self.inner.write(b)
        }
        fn read(&mut self, d: u64) -> Result<Vec<u8>, TransportError> {
            let bytes = self.inner.read(d)?;
            if let (Some(t), Some(s)) = (self.moved_at, &self.stop)
                && self.inner.now_ms() >= t + self.at_ms
            {
                s.request_stop();
                self.stop = None;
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
            "stop at".into()
        }
    }

    #[test]
    fn a_stop_halts_mid_move_with_stop_within_sixty_ms() {
        let t = StopAt {
            inner: link(SimFirmware::Visarm, Faults::none()),
            stop: None,
            at_ms: 300,
            moved_at: None,
        };
        let mut bus = ServoBus::open(t, detect()).unwrap();
        bus.transport_mut().stop = Some(bus.stop_handle());
        let plan = Gate::from_config(&config())
            .plan(
                &target([80.0, 0.0, 0.0, 0.0, 0.0], 0.0),
                bus.pose().as_ref(),
            )
            .unwrap();
        let report = bus.move_to(&plan).unwrap();
        assert!(report.stopped && !report.completed, "{report:?}");
        let latency = report.stop_latency_ms.unwrap();
        eprintln!("in-process simulator: the stop took {latency} ms of simulated time");
        assert!(latency <= 60, "{latency} ms");
        let lines = bus.transport().inner.written_lines().to_vec();
        assert_eq!(
            lines.iter().filter(|l| *l == "STOP").count(),
            1,
            "{lines:?}"
        );
        let pose = bus.pose().unwrap();
        assert!(pose[0] > 5 && pose[0] < 75, "{pose:?}");
        // The device holds what the driver reports.
        let held = bus.transport().inner.firmware().tenths();
        assert_eq!(
            bus.last_angles().unwrap(),
            held.map(|t| f64::from(t) / 10.0)
        );
        // The rest of the way, after the stop was consumed.
        bus.transport_mut().stop = None;
        let rest = Gate::from_config(&config())
            .plan(
                &target([80.0, 0.0, 0.0, 0.0, 0.0], 0.0),
                bus.pose().as_ref(),
            )
            .unwrap();
        assert!(bus.move_to(&rest).unwrap().completed);
    }

    #[test]
    fn a_brownout_mid_move_is_a_reset_and_halts() {
        let mut bus = ServoBus::open(link(SimFirmware::Visarm, Faults::none()), detect()).unwrap();
        bus.transport().firmware().arm(Fault::ResetDuringSet);
        let plan = Gate::from_config(&config())
            .plan(
                &target([30.0, 0.0, 0.0, 0.0, 0.0], 0.0),
                bus.pose().as_ref(),
            )
            .unwrap();
        let e = bus.move_to(&plan).unwrap_err();
        assert!(matches!(e, BusError::Reset(_)), "{e}");
        assert_eq!(bus.pose(), None);
        assert_eq!(bus.resume().unwrap(), [0; 6]);
    }

    #[test]
    fn a_half_degree_step_moves_on_ours() {
        let c = config();
        let mut bus = ServoBus::open(link(SimFirmware::Visarm, Faults::none()), detect()).unwrap();
        let gate = Gate::from_config(&c);
        let (q0, g0) = gate.map().joints_from_servos(&bus.last_angles().unwrap());
        let mut q = q0;
        q[0] += 0.5;
        let plan = gate.plan(&target(q, g0), bus.pose().as_ref()).unwrap();
        let before = bus.last_angles().unwrap();
        assert!(bus.move_to(&plan).unwrap().completed);
        let after = bus.last_angles().unwrap();
        assert!(
            (after[0] - before[0]).abs() > 0.4,
            "{before:?} -> {after:?}"
        );
    }
}
