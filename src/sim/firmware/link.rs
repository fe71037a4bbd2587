//! [`SimLink`]: a [`Transport`] over the firmware model on the simulator's [`SimClock`]. On a
//! jumping clock (the default) reading moves time straight to the firmware's next event, so a
//! long move costs no real time (unit tests, headless runs). On a live clock
//! ([`SimLink::paced`]) time follows the wall clock by itself and a read waits in wall time, so
//! a [`FirmwareProbe`] held by another thread (the physics) sees the channels move as on the rig.

use super::faults::{Faults, Scenario};
use super::model::{DeviceEvent, Firmware, FirmwareParams};
use crate::servo::codec::ServoDeg;
use crate::servo::transport::{Transport, TransportError};
use crate::sim::clock::SimClock;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

/// Longest wall-clock sleep of a live read before it looks again.
pub(crate) const LIVE_WAIT_WALL: Duration = Duration::from_millis(5);

/// How many written lines the link remembers for tests and transcripts; older ones are dropped
/// in halves so that a long session does not grow without bound.
const WRITTEN_LINES_KEPT: usize = 4096;

#[derive(Debug)]
pub struct SimLink {
    firmware: Arc<Mutex<Firmware>>,
    clock: SimClock,
    reopen_pause_ms: u64,
    written: Vec<String>,
    unread: Vec<u8>,
}

/// Read access to the simulated firmware from another thread: the channel angles now.
#[derive(Debug, Clone)]
pub struct FirmwareProbe {
    firmware: Arc<Mutex<Firmware>>,
    clock: SimClock,
}

impl FirmwareProbe {
    /// The link's simulated clock, ms.
    pub fn now_ms(&self) -> u64 {
        self.clock.now_ms()
    }

    /// The channels' PWM angles at the link's current time, deg.
    pub fn channel_angles(&self) -> ServoDeg {
        let now = self.now_ms();
        lock(&self.firmware).channel_angles_at(now)
    }

    /// The same in tenths precision (our firmware holds tenths), deg.
    pub fn channel_deg(&self) -> [f64; crate::servo::CHANNELS] {
        let now = self.now_ms();
        lock(&self.firmware).channel_deg_at(now)
    }

    /// What `GET` would print now.
    pub fn commanded(&self) -> ServoDeg {
        lock(&self.firmware).commanded()
    }
}

fn lock(firmware: &Mutex<Firmware>) -> MutexGuard<'_, Firmware> {
    firmware.lock().unwrap_or_else(PoisonError::into_inner)
}

impl SimLink {
    /// A board powered on and its port opened at simulated time 0: the bootloader runs, then the
    /// sketch prints its banner, as on a real Uno.
    pub fn new(
        params: FirmwareParams,
        faults: Faults,
        scenario: Scenario,
        reopen_pause_ms: u64,
    ) -> Self {
        SimLink {
            firmware: Arc::new(Mutex::new(Firmware::new(params, faults, scenario, 0))),
            clock: SimClock::jumping(),
            reopen_pause_ms,
            written: Vec::new(),
            unread: Vec::new(),
        }
    }

    /// The board running the firmware of `[sim] firmware` (the original without `[sim]`).
    pub fn for_config(config: &crate::config::Config, faults: Faults, scenario: Scenario) -> Self {
        let kind = config
            .sim
            .as_ref()
            .map_or(crate::config::SimFirmware::Original, |s| s.firmware);
        SimLink::new(
            FirmwareParams::for_firmware(&config.serial, kind, &config.firmware),
            faults,
            scenario,
            config.serial.reopen_pause_ms,
        )
    }

    /// The board running the original firmware.
    pub fn from_config(serial: &crate::config::Serial, faults: Faults, scenario: Scenario) -> Self {
        SimLink::new(
            FirmwareParams::from_config(serial),
            faults,
            scenario,
            serial.reopen_pause_ms,
        )
    }

    /// Lets time follow the wall clock: `time_scale` wall seconds per simulated second (1 = real
    /// time, 0.1 = ten times faster; 0 or less jumps, as by default).
    pub fn paced(self, time_scale: f64) -> Self {
        self.clock.set_time_scale(Some(time_scale));
        self
    }

    /// The clock this link and its firmware run on (shared with the rest of the simulator).
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// The firmware model, locked.
    pub fn firmware(&self) -> MutexGuard<'_, Firmware> {
        lock(&self.firmware)
    }

    /// A handle for another thread to watch the channels.
    pub fn probe(&self) -> FirmwareProbe {
        FirmwareProbe {
            firmware: self.firmware.clone(),
            clock: self.clock.clone(),
        }
    }

    /// Lets simulated time pass to `now_ms` (at once, or in wall time when live); output waits
    /// for the next read.
    pub fn advance_to(&mut self, now_ms: u64) {
        while self.clock.now_ms() < now_ms {
            self.clock.wait_until(now_ms, LIVE_WAIT_WALL);
        }
        self.poll();
    }

    /// Runs the firmware up to the clock's now, keeping what it printed for the next read;
    /// returns when it next does something by itself.
    pub(crate) fn poll(&mut self) -> Option<u64> {
        let now = self.clock.now_ms();
        let mut fw = lock(&self.firmware);
        self.unread.extend(fw.poll(now));
        fw.next_event_ms()
    }

    /// What the firmware printed and nobody read yet.
    pub(crate) fn take_unread(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.unread)
    }

    /// How long the port stays closed on a reopen, ms.
    pub(crate) fn reopen_pause_ms(&self) -> u64 {
        self.reopen_pause_ms
    }

    /// The port opens again now (after [`SimLink::reopen_pause_ms`] closed): what the board
    /// printed meanwhile is lost, and opening resets it.
    pub(crate) fn port_opened_now(&mut self) {
        self.unread.clear();
        let now = self.clock.now_ms();
        let mut fw = lock(&self.firmware);
        let _ = fw.poll(now); // printed while the port was closed: nobody listened
        fw.port_opened(now);
    }

    /// The channels' PWM angles now, deg.
    pub fn channel_angles(&self) -> ServoDeg {
        self.probe().channel_angles()
    }

    /// The lines the host wrote, in order, the last few thousand (for tests and transcripts).
    pub fn written_lines(&self) -> &[String] {
        &self.written
    }

    /// What the device did since the last call.
    pub fn take_events(&mut self) -> Vec<DeviceEvent> {
        lock(&self.firmware).take_events()
    }

    fn remember_written(&mut self, line: &[u8]) {
        if self.written.len() >= WRITTEN_LINES_KEPT {
            self.written.drain(..WRITTEN_LINES_KEPT / 2);
        }
        self.written
            .push(String::from_utf8_lossy(line).into_owned());
    }
}

impl Transport for SimLink {
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        for line in bytes.split(|&b| b == b'\n' || b == b'\r') {
            if !line.is_empty() {
                self.remember_written(line);
            }
        }
        let now = self.clock.now_ms();
        lock(&self.firmware).receive(now, bytes);
        Ok(())
    }

    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        loop {
            // The clock first, then the model up to it: a thread starved between the two must
            // not call the deadline passed before what was due by then has been modelled.
            let now = self.clock.now_ms();
            let next = self.poll();
            if !self.unread.is_empty() {
                return Ok(self.take_unread());
            }
            if now >= deadline_ms {
                return Ok(Vec::new());
            }
            // Wait for the firmware's next event or the deadline, whichever comes first.
            let to = next
                .filter(|&t| t > now && t <= deadline_ms)
                .unwrap_or(deadline_ms);
            self.clock.wait_until(to, LIVE_WAIT_WALL);
        }
    }

    fn now_ms(&mut self) -> u64 {
        self.clock.now_ms()
    }

    fn reopen(&mut self) -> Result<(), TransportError> {
        let to = self.clock.now_ms() + self.reopen_pause_ms;
        while self.clock.now_ms() < to {
            self.clock.wait_until(to, LIVE_WAIT_WALL);
        }
        self.port_opened_now();
        Ok(())
    }

    fn name(&self) -> String {
        "simulated firmware (in-process)".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::{BusSettings, Gate, ServoBus, Target};
    use std::time::Instant;

    fn config() -> crate::config::Config {
        crate::config::shipped()
    }

    #[test]
    fn jumping_link_reads_the_banner_at_its_model_time() {
        let mut link = SimLink::from_config(&config().serial, Faults::none(), Scenario::default());
        assert_eq!(link.read(100).unwrap(), b"");
        assert_eq!(link.now_ms(), 100);
        // Printed at 2800 ms; its 7 bytes take 0.6 ms on the wire at 115200 baud.
        assert_eq!(link.read(10_000).unwrap(), b"READY\r\n");
        assert_eq!(link.now_ms(), 2801);
    }

    #[test]
    fn a_probe_on_another_thread_watches_a_paced_move() {
        let c = config();
        let link = SimLink::from_config(&c.serial, Faults::none(), Scenario::default()).paced(0.02);
        let probe = link.probe();
        let mut bus = ServoBus::open(link, BusSettings::from_config(&c)).unwrap();
        let plan = Gate::from_config(&c)
            .plan(
                &Target {
                    joints_deg: [20.0, 0.0, 0.0, 0.0, 0.0],
                    gripper_deg: Some(0.0),
                },
                bus.pose().as_ref(),
            )
            .unwrap();
        // The watcher says when it has its first sample: the move starts only after it, so a
        // loaded machine cannot schedule the watcher in after the base has begun to turn.
        let (watching, watching_rx) = std::sync::mpsc::channel();
        let mut watching = Some(watching);
        let watcher = std::thread::spawn(move || {
            let mut seen = Vec::new();
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(20) {
                let a = probe.channel_angles()[0];
                if seen.last() != Some(&a) {
                    seen.push(a);
                }
                if let Some(w) = watching.take() {
                    let _ = w.send(());
                }
                if a == 20 {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            seen
        });
        watching_rx.recv_timeout(Duration::from_secs(20)).unwrap();
        let wall = Instant::now();
        assert!(bus.move_to(&plan).unwrap().completed);
        let took = wall.elapsed();
        let seen = watcher.join().unwrap();
        // The base went through intermediate angles, not straight from 0 to 20.
        assert!(
            seen.len() > 3 && seen.first() == Some(&0) && seen.last() == Some(&20),
            "{seen:?}"
        );
        assert!(seen.windows(2).all(|w| w[1] > w[0]), "{seen:?}");
        // Paced: the move took (at least) its modelled time, scaled.
        assert!(
            took >= Duration::from_millis((plan.total_ms() as f64 * 0.02) as u64),
            "{took:?}"
        );
    }
}
