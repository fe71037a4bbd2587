//! The simulated device over a real pseudo-terminal: the reference transcript byte for byte,
//! the timing model, the receive buffer, and boot on open.

use crate::support::*;
use std::time::{Duration, Instant};

#[test]
fn first_stdout_line_is_the_pty_path_and_boot_prints_ready() {
    let dev = Device::spawn(0.05, &[]);
    let mut raw = dev.open_raw();
    assert_eq!(raw.read_until(b"\r\n"), b"READY\r\n");
    dev.wait_log("a reset through the bootloader on open", |l| {
        l.iter().any(|s| s.contains("port opened"))
    });
}

#[test]
fn every_reference_transcript_line_byte_for_byte() {
    let dev = Device::spawn(0.05, &[]);
    let mut raw = dev.open_raw();
    assert_eq!(raw.read_until(b"\r\n"), b"READY\r\n");
    let transcript: &[(&str, &str)] = &[
        ("GET", "RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n"),
        (
            "SET 10 0 0 0 0 0",
            "RAW: 'SET 10 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n",
        ),
        (
            "SET 1.5 2 3 4 5 6",
            "RAW: 'SET 1.5 2 3 4 5 6'\r\nCOUNT=1\r\nERR BAD_FORMAT\r\n",
        ),
        (
            "SET 200 -200 0 0 0 0",
            "RAW: 'SET 200 -200 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n",
        ),
        ("GET", "RAW: 'GET'\r\nANGLES 90.0 -90.0 0.0 0.0 0.0 0.0\r\n"),
        ("HELLO", "RAW: 'HELLO'\r\nERR UNKNOWN_CMD\r\n"),
        (
            "SET 0 0 0 0 0",
            "RAW: 'SET 0 0 0 0 0'\r\nCOUNT=5\r\nERR BAD_FORMAT\r\n",
        ),
        // Prefix and case rules, extra tokens, trimming.
        (
            "GETX",
            "RAW: 'GETX'\r\nANGLES 90.0 -90.0 0.0 0.0 0.0 0.0\r\n",
        ),
        ("get", "RAW: 'get'\r\nERR UNKNOWN_CMD\r\n"),
        (
            "  SET 10 0 0 0 0 0 0  ",
            "RAW: 'SET 10 0 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n",
        ),
    ];
    for (command, expected) in transcript {
        raw.send(format!("{command}\n").as_bytes());
        let got = raw.read_exact_len(expected.len());
        assert_eq!(
            String::from_utf8_lossy(&got),
            *expected,
            "after {command:?}"
        );
    }
    // \r ends a line too; the \n of \r\n is an empty line and ignored.
    raw.send(b"GET\r\n");
    let expected = "RAW: 'GET'\r\nANGLES 10.0 0.0 0.0 0.0 0.0 0.0\r\n";
    assert_eq!(
        String::from_utf8_lossy(&raw.read_exact_len(expected.len())),
        expected
    );
    assert!(
        raw.read_for(Duration::from_millis(100)).is_empty(),
        "nothing more after the last reply"
    );
    dev.wait_log("every line", |l| {
        l.iter().filter(|s| s.starts_with("rx: ")).count() > transcript.len()
    });
    let received = dev.received();
    assert_eq!(received.len(), transcript.len() + 1);
    assert_eq!(received[9], "SET 10 0 0 0 0 0 0");
}

#[test]
fn a_set_lasts_what_the_timing_model_says() {
    let scale = 0.05;
    let dev = Device::spawn(scale, &[]);
    let mut raw = dev.open_raw();
    raw.read_until(b"READY\r\n");
    raw.send(b"SET 10 0 0 0 0 0\n");
    raw.read_until(b"READY\r\n");
    // 81 + 91 + 4 steps of 49 ms = 8624 ms of device time.
    let model = visarm::servo::TimingModel::from_config(&config().serial).with_time_scale(scale);
    let motion_ms = model.set_motion_ms(&[10, 0, 0, 0, 0, 0], &[200, -200, 0, 0, 0, 0], 90);
    assert_eq!(motion_ms, 8624);
    let start = Instant::now();
    raw.send(b"SET 200 -200 0 0 0 0\n");
    raw.read_until(b"COUNT=6\r\n");
    raw.read_until(b"READY\r\n");
    let took = start.elapsed();
    // The device can never be faster than its model (plus clock rounding).
    let floor = Duration::from_millis(model.host_ms(motion_ms) - 2);
    assert!(
        took >= floor,
        "READY after {took:?}, the model needs {floor:?}"
    );
}

#[test]
fn bytes_sent_during_a_move_wait_in_a_ring_of_63_bytes_and_overflow_is_lost() {
    let dev = Device::spawn(0.05, &[]);
    let mut raw = dev.open_raw();
    raw.read_until(b"READY\r\n");
    // A 26.8 s (model; 1.3 s here) move, then 25 GETs (100 bytes) while it runs: the 64-byte
    // ring keeps a slot free, so only 63 bytes (15 GETs and a `GET` without its newline) fit and
    // the rest is lost, as on the real Uno.
    let mut burst = b"SET 90 -90 90 -90 90 -90\n".to_vec();
    burst.extend("GET\n".repeat(25).as_bytes());
    raw.send(&burst);
    raw.read_until(b"READY\r\n");
    let reply = b"RAW: 'GET'\r\nANGLES 90.0 -90.0 90.0 -90.0 90.0 -90.0\r\n";
    for _ in 0..15 {
        assert_eq!(
            raw.read_until(reply).len(),
            reply.len(),
            "nothing between the replies"
        );
    }
    assert!(
        raw.read_for(Duration::from_millis(200)).is_empty(),
        "a 16th reply"
    );
    drop(raw);
    dev.assert_received(&[&["SET 90 -90 90 -90 90 -90"], &["GET"; 15][..]].concat());
    let lost: usize = dev
        .log()
        .iter()
        .filter_map(|l| l.split("receive buffer full, ").nth(1))
        .map(|rest| rest.split(' ').next().unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(lost, 37);
}

#[test]
fn instant_time_scale_still_orders_the_replies() {
    let dev = Device::spawn(0.0, &[]);
    let mut raw = dev.open_raw();
    assert_eq!(raw.read_until(b"\r\n"), b"READY\r\n");
    raw.send(b"SET 90 90 90 90 90 90\nGET\n");
    let expected = "RAW: 'SET 90 90 90 90 90 90'\r\nCOUNT=6\r\nREADY\r\nRAW: 'GET'\r\nANGLES 90.0 90.0 90.0 90.0 90.0 90.0\r\n";
    assert_eq!(
        String::from_utf8_lossy(&raw.read_exact_len(expected.len())),
        expected
    );
}

#[test]
fn reopening_the_port_resets_the_board() {
    let dev = Device::spawn(0.05, &[]);
    {
        let mut raw = dev.open_raw();
        raw.read_until(b"READY\r\n");
        raw.send(b"SET 5 5 5 5 5 5\n");
        raw.read_until(b"READY\r\n");
    }
    dev.wait_log("the close", |l| l.iter().any(|s| s.contains("port closed")));
    let mut raw = dev.open_raw();
    raw.read_until(b"READY\r\n");
    raw.send(b"GET\n");
    assert!(raw.read_until(b"ANGLES").ends_with(b"ANGLES"));
    assert_eq!(raw.read_until(b"\r\n"), b" 0.0 0.0 0.0 0.0 0.0 0.0\r\n");
}

#[test]
fn a_line_of_only_blanks_is_echoed_empty_and_answered_unknown() {
    let dev = Device::spawn(0.05, &[]);
    let mut raw = dev.open_raw();
    raw.read_until(b"READY\r\n");
    raw.send(b" \t \n\r\nGET\n");
    let expected = "RAW: ''\r\nERR UNKNOWN_CMD\r\nRAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n";
    assert_eq!(
        String::from_utf8_lossy(&raw.read_exact_len(expected.len())),
        expected,
        "the empty line of \\r\\n is ignored, the blank one is not"
    );
}

#[test]
fn a_huge_line_is_cut_at_the_line_capacity_not_echoed_in_full() {
    let dev = Device::spawn(0.05, &[]);
    let capacity = config().serial.line_capacity_bytes;
    let mut raw = dev.open_raw();
    raw.read_until(b"READY\r\n");
    // 100 KB: 8.7 s on the wire at 115200 baud (0.4 s here).
    let line = format!("GET{}\n", "x".repeat(100_000));
    raw.send(line.as_bytes());
    let echo = raw.read_until(b"'\r\n");
    assert_eq!(echo.len(), "RAW: '".len() + capacity + "'\r\n".len());
    assert!(echo.starts_with(b"RAW: 'GETxxx"));
    assert_eq!(
        raw.read_until(b"\r\n"),
        b"ANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n"
    );
}
