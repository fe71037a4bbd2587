//! [`SimLink`]: a [`Transport`] over the firmware model on a simulated clock. By default
//! reading jumps the clock straight to the firmware's next event, so a long move costs no real
//! time (unit tests). [`SimLink::paced`] instead lets the simulated clock follow the wall clock
//! scaled by a time scale, in small ticks, so that a [`FirmwareProbe`] held by another thread
//! (the physics simulator) sees the channels move as they would on the rig.

use super::faults::{Faults, Scenario};
use super::model::{DeviceEvent, Firmware, FirmwareParams};
use crate::servo::codec::ServoDeg;
use crate::servo::transport::{Transport, TransportError};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

/// Longest simulated-clock tick of a paced link, in wall ms.
const PACED_TICK_WALL_MS: f64 = 5.0;

#[derive(Debug)]
pub struct SimLink {
    firmware: Arc<Mutex<Firmware>>,
    now_ms: Arc<AtomicU64>,
    /// Wall seconds per simulated second; None: jump.
    pace: Option<f64>,
    reopen_pause_ms: u64,
    written: Vec<String>,
    unread: Vec<u8>,
}

/// Read access to the simulated firmware from another thread: the channel angles now.
#[derive(Debug, Clone)]
pub struct FirmwareProbe {
    firmware: Arc<Mutex<Firmware>>,
    now_ms: Arc<AtomicU64>,
}

impl FirmwareProbe {
    /// The link's simulated clock, ms.
    pub fn now_ms(&self) -> u64 {
        self.now_ms.load(Ordering::SeqCst)
    }

    /// The channels' PWM angles at the link's current time, deg.
    pub fn channel_angles(&self) -> ServoDeg {
        let now = self.now_ms();
        lock(&self.firmware).channel_angles_at(now)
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
            now_ms: Arc::new(AtomicU64::new(0)),
            pace: None,
            reopen_pause_ms,
            written: Vec::new(),
            unread: Vec::new(),
        }
    }

    pub fn from_config(serial: &crate::config::Serial, faults: Faults, scenario: Scenario) -> Self {
        SimLink::new(
            FirmwareParams::from_config(serial),
            faults,
            scenario,
            serial.reopen_pause_ms,
        )
    }

    /// Lets reads take real time: `time_scale` wall seconds per simulated second (1 = real time,
    /// 0.1 = ten times faster; 0 or less jumps, as by default).
    pub fn paced(mut self, time_scale: f64) -> Self {
        self.pace = (time_scale.is_finite() && time_scale > 0.0).then_some(time_scale);
        self
    }

    /// The firmware model, locked.
    pub fn firmware(&self) -> MutexGuard<'_, Firmware> {
        lock(&self.firmware)
    }

    /// A handle for another thread to watch the channels.
    pub fn probe(&self) -> FirmwareProbe {
        FirmwareProbe {
            firmware: self.firmware.clone(),
            now_ms: self.now_ms.clone(),
        }
    }

    /// Lets simulated time pass (a simulator tick); output waits for the next read.
    pub fn advance_to(&mut self, now_ms: u64) {
        let now = self.clock().max(now_ms);
        self.set_clock(now);
        let out = lock(&self.firmware).poll(now);
        self.unread.extend(out);
    }

    /// The channels' PWM angles now, deg.
    pub fn channel_angles(&self) -> ServoDeg {
        self.probe().channel_angles()
    }

    /// Every line the host wrote, in order (for tests).
    pub fn written_lines(&self) -> &[String] {
        &self.written
    }

    /// What the device did since the last call.
    pub fn take_events(&mut self) -> Vec<DeviceEvent> {
        lock(&self.firmware).take_events()
    }

    fn clock(&self) -> u64 {
        self.now_ms.load(Ordering::SeqCst)
    }

    fn set_clock(&self, now_ms: u64) {
        self.now_ms.fetch_max(now_ms, Ordering::SeqCst);
    }

    /// Moves the clock to `to_ms`: at once, or in wall-clock ticks when paced.
    fn run_clock_to(&mut self, to_ms: u64) {
        match self.pace {
            None => self.set_clock(to_ms),
            Some(scale) => {
                let tick_ms = ((PACED_TICK_WALL_MS / scale) as u64).max(1);
                while self.clock() < to_ms {
                    let next = (self.clock() + tick_ms).min(to_ms);
                    let wall = (next - self.clock()) as f64 * scale;
                    std::thread::sleep(Duration::from_secs_f64(wall / 1000.0));
                    self.set_clock(next);
                }
            }
        }
    }
}

impl Transport for SimLink {
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        let mut line = Vec::new();
        for &b in bytes {
            if b == b'\n' || b == b'\r' {
                if !line.is_empty() {
                    self.written
                        .push(String::from_utf8_lossy(&line).into_owned());
                }
                line.clear();
            } else {
                line.push(b);
            }
        }
        let now = self.clock();
        lock(&self.firmware).receive(now, bytes);
        Ok(())
    }

    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        loop {
            let now = self.clock();
            let (out, next) = {
                let mut fw = lock(&self.firmware);
                (fw.poll(now), fw.next_event_ms())
            };
            self.unread.extend(out);
            if !self.unread.is_empty() {
                return Ok(std::mem::take(&mut self.unread));
            }
            if now >= deadline_ms {
                return Ok(Vec::new());
            }
            let to = next
                .filter(|&t| t <= deadline_ms)
                .unwrap_or(deadline_ms)
                .max(now);
            self.run_clock_to(to);
            if next.is_none_or(|t| t > deadline_ms) && self.clock() >= deadline_ms {
                let out = lock(&self.firmware).poll(self.clock());
                return Ok(out);
            }
        }
    }

    fn now_ms(&mut self) -> u64 {
        self.clock()
    }

    fn reopen(&mut self) -> Result<(), TransportError> {
        self.unread.clear();
        let to = self.clock() + self.reopen_pause_ms;
        self.run_clock_to(to);
        let mut fw = lock(&self.firmware);
        let _ = fw.poll(to); // printed while the port was closed: nobody listened
        fw.port_opened(to);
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
        assert_eq!(link.read(10_000).unwrap(), b"READY\r\n");
        assert_eq!(link.now_ms(), 2800);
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
        let watcher = std::thread::spawn(move || {
            let mut seen = Vec::new();
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(20) {
                let a = probe.channel_angles()[0];
                if seen.last() != Some(&a) {
                    seen.push(a);
                }
                if a == 20 {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            seen
        });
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
