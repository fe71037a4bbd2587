//! The `[serial]` and `[safety]` checks the servo bus relies on.

use std::path::Path;
use visarm::config::Config;

const SHIPPED: &str = include_str!("../../config/visarm.toml");

fn refused(from: &str, to: &str) -> String {
    assert!(SHIPPED.contains(from), "the shipped config has no {from:?}");
    let text = SHIPPED.replacen(from, to, 1);
    Config::parse(&text, Path::new("visarm.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn shipped_config_loads() {
    let c = Config::parse(SHIPPED, Path::new("visarm.toml")).unwrap();
    assert_eq!(c.serial.step_ms, 49);
    assert!(c.serial.reply_margin_ms > c.serial.boot_banner_ms);
}

#[test]
fn a_segment_must_fit_one_degree_on_every_channel() {
    let e = refused("max_segment_ms = 2500", "max_segment_ms = 500");
    assert!(
        e.contains("safety.max_segment_ms") && e.contains("588 ms"),
        "{e}"
    );
}

#[test]
fn boot_timeout_must_cover_the_boot() {
    let e = refused("boot_timeout_ms = 3500", "boot_timeout_ms = 2000");
    assert!(
        e.contains("serial.boot_timeout_ms") && e.contains("2800 ms"),
        "{e}"
    );
}

#[test]
fn the_receive_buffer_must_hold_a_set() {
    let e = refused("rx_buffer_bytes = 64", "rx_buffer_bytes = 16");
    assert!(e.contains("serial.rx_buffer_bytes"), "{e}");
}

#[test]
fn a_zero_reply_margin_is_refused() {
    let e = refused("reply_margin_ms = 1500", "reply_margin_ms = 0");
    assert!(e.contains("serial.reply_margin_ms"), "{e}");
}

#[test]
fn a_missing_firmware_timing_key_is_refused() {
    let e = refused("bootloader_ms = 1500 ", "");
    assert!(e.contains("bootloader_ms"), "{e}");
}
