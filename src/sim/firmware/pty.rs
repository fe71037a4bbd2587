//! `visarm sim device --pty`: the firmware model served on a pseudo-terminal, on the wall
//! clock scaled by `time_scale` (1 = real time, 0.1 = ten times faster, 0 = instant). The
//! client opening the slave side is the Uno's DTR reset; while nobody has it open, output is
//! lost as it would be on a real board.

use super::faults::{Faults, Scenario};
use super::model::{DeviceEvent, Firmware, FirmwareParams};
use crate::time_scale::TimeScale;
use serialport::{SerialPort, TTYPort};
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// Longest the loop sleeps before looking at the clock again, wall ms.
const POLL_MS: u64 = 10;

/// Why the pty device could not start.
#[derive(Debug, thiserror::Error)]
pub enum PtyError {
    #[error("cannot open a pseudo-terminal: {0}")]
    Open(#[source] serialport::Error),
    #[error("the pseudo-terminal has no path")]
    NoPath,
    #[error("cannot print the path: {0}")]
    PrintPath(#[source] std::io::Error),
}

/// Opens a pty, writes its path as one line to `path_out`, then serves forever. Every line the
/// firmware reads (and every reset, banner, overflow, armed fault) goes to `log`.
pub fn serve_pty(
    params: FirmwareParams,
    faults: Faults,
    scenario: Scenario,
    time_scale: TimeScale,
    path_out: &mut dyn Write,
    log: &mut dyn Write,
) -> Result<(), PtyError> {
    let time_scale = time_scale.factor();
    let (mut master, slave) = TTYPort::pair().map_err(PtyError::Open)?;
    let path = slave.name().ok_or(PtyError::NoPath)?;
    // Nobody holds the slave now: the master sees a hang-up until a client opens the path.
    drop(slave);
    writeln!(path_out, "{path}")
        .and_then(|_| path_out.flush())
        .map_err(PtyError::PrintPath)?;

    let start = Instant::now();
    let mut instant_ms = 0u64; // the device clock when time_scale is 0
    let clock = |instant_ms: u64| -> u64 {
        if time_scale > 0.0 {
            (start.elapsed().as_secs_f64() * 1000.0 / time_scale) as u64
        } else {
            instant_ms
        }
    };
    let deadman_ms = params.visarm.deadman_ms;
    let mut fw = Firmware::new(params, faults, scenario, clock(instant_ms));
    let mut connected = false;
    // When the firmware last read bytes: on its clock, and on the wall's.
    let mut last_rx_ms = 0u64;
    let mut last_rx_wall = Instant::now();
    let mut buf = [0u8; 512];
    loop {
        let now = clock(instant_ms);
        let wait_ms = match (time_scale > 0.0, fw.next_event_ms()) {
            (true, Some(t)) => ((t.saturating_sub(now)) as f64 * time_scale)
                .ceil()
                .clamp(1.0, POLL_MS as f64) as u64,
            _ => POLL_MS,
        };
        let _ = master.set_timeout(Duration::from_millis(wait_ms));
        match master.read(&mut buf) {
            Ok(n) => {
                let now = clock(instant_ms);
                if !connected {
                    connected = true;
                    client_opened(&mut fw, now);
                }
                fw.receive(now, buf.get(..n).unwrap_or_default());
                last_rx_ms = now;
                last_rx_wall = Instant::now();
            }
            Err(e) if e.kind() == ErrorKind::TimedOut => {
                if !connected {
                    connected = true;
                    client_opened(&mut fw, clock(instant_ms));
                }
            }
            Err(_) => {
                // Hang-up: the client closed the port (or has not opened it yet).
                if connected {
                    let _ = writeln!(log, "event: port closed by the host");
                }
                connected = false;
                std::thread::sleep(Duration::from_millis(POLL_MS / 2));
            }
        }
        let mut out = Vec::new();
        if time_scale == 0.0 {
            // Instant, but a timed MOVE lives on the host's keep-alives: its clock runs past the
            // dead-man only once the host has been silent that long on the wall clock too.
            let host_silent = last_rx_wall.elapsed() >= Duration::from_millis(deadman_ms);
            while let Some(t) = fw.next_event_ms() {
                if fw.is_moving_timed() && !host_silent && t > last_rx_ms + deadman_ms {
                    break;
                }
                instant_ms = instant_ms.max(t);
                out.extend(fw.poll(instant_ms));
            }
        }
        out.extend(fw.poll(clock(instant_ms)));
        // Log first: whatever a reply answers is on stderr before the reply is on the pty.
        for event in fw.take_events() {
            let _ = writeln!(log, "{}", describe(&event));
        }
        let _ = log.flush();
        send(&mut master, connected, &out);
    }
}

/// A client opened the port: what the board printed while nobody listened is gone (a loaded
/// machine can notice the open late, and a stale banner must not reach the new client), then
/// DTR resets the board.
fn client_opened(fw: &mut Firmware, now_ms: u64) {
    let _ = fw.poll(now_ms);
    fw.port_opened(now_ms);
}

fn send(master: &mut TTYPort, connected: bool, bytes: &[u8]) {
    if connected && !bytes.is_empty() {
        let _ = master.write_all(bytes);
    }
}

/// One stderr line per event; `rx: <line>` for every line the firmware read.
pub fn describe(event: &DeviceEvent) -> String {
    match event {
        DeviceEvent::Line { line, .. } => format!("rx: {line}"),
        DeviceEvent::Reset {
            at_ms,
            bootloader,
            reason,
        } => {
            let how = if *bootloader {
                "through the bootloader"
            } else {
                "straight into the sketch"
            };
            format!("event: t={at_ms} ms reset {how} ({reason})")
        }
        DeviceEvent::Booted { at_ms } => format!("event: t={at_ms} ms READY banner"),
        DeviceEvent::Overflow { at_ms, lost_bytes } => {
            format!("event: t={at_ms} ms receive buffer full, {lost_bytes} bytes lost")
        }
        DeviceEvent::FaultArmed { at_ms, fault } => {
            format!("event: t={at_ms} ms fault {fault} armed")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_noticed_open_sends_only_the_new_boot_banner() {
        let config = crate::config::shipped();
        let params = FirmwareParams::from_config(&config.serial);
        let mut fw = Firmware::new(params, Faults::none(), Scenario::default(), 0);
        // The device loop was delayed past its power-on banner before it saw the client.
        let late = 3 * (params.bootloader_ms + params.boot_banner_ms);
        client_opened(&mut fw, late);
        assert_eq!(fw.poll(late), b"", "the power-on banner went to nobody");
        // The banner is printed then and has left the wire within a ms.
        let booted = late + params.bootloader_ms + params.boot_banner_ms;
        assert_eq!(fw.poll(booted + 1), b"READY\r\n");
    }
}
