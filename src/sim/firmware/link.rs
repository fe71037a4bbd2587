//! [`SimLink`]: a [`Transport`] over the firmware model on a simulated clock. Reading jumps the
//! clock straight to the firmware's next event, so a long move costs no real time. The
//! simulator backend drives the same link and reads the channel angles from the model.

use super::faults::{Faults, Scenario};
use super::model::{DeviceEvent, Firmware, FirmwareParams};
use crate::servo::transport::{Transport, TransportError};

#[derive(Debug, Clone)]
pub struct SimLink {
    firmware: Firmware,
    now_ms: u64,
    reopen_pause_ms: u64,
    written: Vec<String>,
    partial: Vec<u8>,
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
            firmware: Firmware::new(params, faults, scenario, 0),
            now_ms: 0,
            reopen_pause_ms,
            written: Vec::new(),
            partial: Vec::new(),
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

    pub fn firmware(&self) -> &Firmware {
        &self.firmware
    }

    pub fn firmware_mut(&mut self) -> &mut Firmware {
        &mut self.firmware
    }

    /// Lets simulated time pass (the simulator's tick); output accumulates for the next read.
    pub fn advance_to(&mut self, now_ms: u64) {
        self.now_ms = self.now_ms.max(now_ms);
        let out = self.firmware.poll(self.now_ms);
        self.firmware_unread(out);
    }

    /// The channels' PWM angles now, deg.
    pub fn channel_angles(&self) -> crate::servo::ServoDeg {
        self.firmware.channel_angles_at(self.now_ms)
    }

    /// Every line the host wrote, in order (for tests).
    pub fn written_lines(&self) -> &[String] {
        &self.written
    }

    /// What the device did since the last call.
    pub fn take_events(&mut self) -> Vec<DeviceEvent> {
        self.firmware.take_events()
    }

    fn firmware_unread(&mut self, bytes: Vec<u8>) {
        self.partial.extend(bytes);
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
        self.firmware.receive(self.now_ms, bytes);
        Ok(())
    }

    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        loop {
            let out = self.firmware.poll(self.now_ms);
            self.partial.extend(out);
            if !self.partial.is_empty() {
                return Ok(std::mem::take(&mut self.partial));
            }
            match self.firmware.next_event_ms() {
                Some(t) if t <= deadline_ms => self.now_ms = self.now_ms.max(t),
                _ => {
                    self.now_ms = self.now_ms.max(deadline_ms);
                    let out = self.firmware.poll(self.now_ms);
                    return Ok(out);
                }
            }
        }
    }

    fn now_ms(&mut self) -> u64 {
        self.now_ms
    }

    fn reopen(&mut self) -> Result<(), TransportError> {
        self.partial.clear();
        self.now_ms += self.reopen_pause_ms;
        let _ = self.firmware.poll(self.now_ms); // printed while closed: nobody listened
        self.firmware.port_opened(self.now_ms);
        Ok(())
    }

    fn name(&self) -> String {
        "simulated firmware (in-process)".to_string()
    }
}
