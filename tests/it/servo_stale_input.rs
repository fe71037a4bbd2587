//! Opening the port drops what was already waiting in it: a `READY` left over from before is
//! not the boot banner of this connection.

use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::time::{Duration, Instant};
use visarm::servo::{BusSettings, SerialTransport, ServoBus};

/// Answers one `GET` and then the `HELLO` that follows it as the original does, like a board
/// that did not reset on open; hands the master back open, so that the host can read the
/// replies until the test drops it.
fn answer_get(mut master: TTYPort) -> std::thread::JoinHandle<(Vec<u8>, TTYPort)> {
    std::thread::spawn(move || {
        let mut got = Vec::new();
        master.set_timeout(Duration::from_millis(50)).unwrap();
        read_until(&mut master, &mut got, b"GET\n");
        master
            .write_all(b"RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n")
            .unwrap();
        read_until(&mut master, &mut got, b"HELLO\n");
        master
            .write_all(b"RAW: 'HELLO'\r\nERR UNKNOWN_CMD\r\n")
            .unwrap();
        (got, master)
    })
}

/// Reads from the master until what it got ends with `end` (or gives up after 30 s).
fn read_until(master: &mut TTYPort, got: &mut Vec<u8>, end: &[u8]) {
    let give_up = Instant::now() + Duration::from_secs(30);
    let mut buf = [0u8; 64];
    while Instant::now() < give_up && !got.ends_with(end) {
        if let Ok(n) = master.read(&mut buf) {
            got.extend_from_slice(&buf[..n]);
        }
    }
}

#[test]
fn a_ready_left_in_the_port_is_not_taken_for_the_banner() {
    let (mut master, slave) = TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    // Printed before this connection opened: stale, and waiting in the port when it opens.
    master.write_all(b"READY\r\n").unwrap();
    master.flush().unwrap();
    let give_up = Instant::now() + Duration::from_secs(30);
    while slave.bytes_to_read().unwrap() < 7 {
        assert!(Instant::now() < give_up, "the stale READY never arrived");
        std::thread::sleep(Duration::from_millis(1));
    }
    let config = crate::support::config();
    let mut settings = BusSettings::from_config(&config);
    settings.boot_timeout_ms = 300; // no banner will come: this board does not reset
    let device = answer_get(master);
    let transport = SerialTransport::from_config(&path, &config.serial).unwrap();
    let bus = ServoBus::open(transport, settings).unwrap();
    assert!(
        !bus.banner_seen(),
        "the stale READY was taken for the boot banner"
    );
    assert_eq!(bus.pose(), Some([0; 6]));
    let (got, master) = device.join().unwrap();
    assert_eq!(got, b"GET\nHELLO\n");
    drop((master, slave));
}
