//! Our Uno firmware (`firmware/`), built with gcc-avr and run on a simulated ATmega328P
//! (simavr) under our harness (`firmware/harness/`): the UART on a pty, a PCA9685 on the TWI
//! bus whose pulse widths the harness logs with their AVR time. The original commands give the
//! original bytes (docs/firmware.md) and work through the project's driver; the new ones
//! (docs/visarm-firmware.md) are checked on the PWM the simulated chip outputs, in AVR time.
//!
//! Skipped, with a message, only when the AVR toolchain or simavr is not installed (`./dev`
//! installs them).

use crate::support::{PATIENCE, config};
use serialport::TTYPort;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use visarm::servo::{BusSettings, Gate, SerialTransport, ServoBus, Target};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// One servo frame of the firmware (rig.h FRAME_MS), µs.
const FRAME_US: u64 = 20_000;
/// One byte on the 115200 8N1 wire, µs.
const BYTE_US: u64 = 87;

/// What is missing for the AVR build, if anything.
fn missing_toolchain() -> Option<&'static str> {
    let on_path = |tool: &str| {
        Command::new("sh")
            .args(["-c", &format!("command -v {tool}")])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false)
    };
    if !on_path("avr-gcc") || !on_path("avr-g++") {
        return Some("gcc-avr");
    }
    if !Path::new("/usr/lib/avr/include/avr/io.h").exists() {
        return Some("avr-libc");
    }
    if !Path::new("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h").exists() {
        return Some("arduino-core-avr");
    }
    if !Path::new("/usr/include/simavr/sim_avr.h").exists() {
        return Some("libsimavr-dev");
    }
    None
}

/// Builds the firmware and the harness (a no-op when `./dev test` already did), one build at a
/// time across the test processes. None (after saying why) when the toolchain is missing.
fn build() -> Option<(PathBuf, PathBuf)> {
    if let Some(pkg) = missing_toolchain() {
        eprintln!(
            "SKIPPED: the AVR toolchain is not installed ({pkg} missing); `./dev test` installs it"
        );
        return None;
    }
    let out = PathBuf::from(ROOT).join("target/firmware");
    std::fs::create_dir_all(&out).unwrap();
    let o = Command::new("flock")
        .arg(out.join("build.lock"))
        .args(["make", "-s", "--no-print-directory", "-C"])
        .arg(PathBuf::from(ROOT).join("firmware"))
        .args(["all", "harness"])
        .output()
        .expect("run make");
    assert!(
        o.status.success(),
        "the firmware build failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    Some((out.join("visarm-harness"), out.join("visarm.elf")))
}

/// The harness running the firmware, killed on drop.
struct Avr {
    child: Child,
    path: String,
    log: Arc<Mutex<Vec<String>>>,
}

impl Avr {
    /// None when the toolchain is missing (the test then returns).
    fn spawn(extra: &[&str]) -> Option<Avr> {
        let (harness, elf) = build()?;
        let mut child = Command::new(harness)
            .args(extra)
            .arg(elf)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the harness");
        let mut path = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut path)
            .unwrap();
        let log = Arc::new(Mutex::new(Vec::new()));
        let sink = log.clone();
        let stderr = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                sink.lock().unwrap().push(line);
            }
        });
        Some(Avr {
            child,
            path: path.trim().to_string(),
            log,
        })
    }

    fn log(&self) -> Vec<String> {
        self.log.lock().unwrap().clone()
    }

    /// Opens the pty (DTR: the AVR resets) and waits for the boot banner.
    fn client(&self) -> Client {
        let port = serialport::new(&self.path, 115_200)
            .timeout(Duration::from_millis(20))
            .open_native()
            .expect("open the pty");
        let mut c = Client {
            port,
            buf: Vec::new(),
        };
        assert_eq!(c.line(), "READY", "the boot banner");
        c
    }

    /// The AVR time (µs) of the first `kind` event whose text satisfies `pred`, waiting for it.
    fn event(&self, kind: &str, pred: impl Fn(&str) -> bool) -> (u64, String) {
        self.event_after(kind, 0, pred)
    }

    /// [`Avr::event`] among the events later than `after` (AVR µs). The log reaches the test
    /// through a pipe: an event can come after the reply it caused, so this waits for it.
    fn event_after(&self, kind: &str, after: u64, pred: impl Fn(&str) -> bool) -> (u64, String) {
        let start = Instant::now();
        loop {
            if let Some(e) = events(&self.log(), kind)
                .into_iter()
                .find(|(at, t)| *at > after && pred(t))
            {
                return e;
            }
            assert!(
                start.elapsed() < PATIENCE,
                "no {kind} event as wanted in {:#?}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits until the log holds everything the harness did up to now (it prints a mark on
    /// SIGUSR2, after every earlier event).
    fn flushed(&self) {
        let marks = events(&self.log(), "mark").len();
        self.signal("-USR2");
        let start = Instant::now();
        while events(&self.log(), "mark").len() <= marks {
            assert!(start.elapsed() < PATIENCE, "no mark from the harness");
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Every PWM update: (AVR µs, counts of channels 0..5).
    fn pwm(&self) -> Vec<(u64, [u16; 6])> {
        events(&self.log(), "pwm")
            .into_iter()
            .map(|(t, rest)| {
                let v: Vec<u16> = rest.split(' ').map(|s| s.parse().unwrap()).collect();
                (t, <[u16; 6]>::try_from(v).unwrap())
            })
            .collect()
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([sig, &self.child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok);
    }
}

impl Drop for Avr {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `kind <t_us> <rest>` lines of the harness log.
fn events(log: &[String], kind: &str) -> Vec<(u64, String)> {
    log.iter()
        .filter_map(|l| {
            let rest = l.strip_prefix(kind)?.strip_prefix(' ')?;
            let (t, text) = rest.split_once(' ').unwrap_or((rest, ""));
            Some((t.parse().ok()?, text.to_string()))
        })
        .collect()
}

/// A raw line client of the pty.
struct Client {
    port: TTYPort,
    buf: Vec<u8>,
}

impl Client {
    fn send(&mut self, line: &str) {
        self.port.write_all(line.as_bytes()).unwrap();
        self.port.write_all(b"\n").unwrap();
        self.port.flush().unwrap();
    }

    fn fill(&mut self) {
        let mut chunk = [0u8; 256];
        match self.port.read(&mut chunk) {
            Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("read from the pty: {e}"),
        }
    }

    /// Exactly `len` bytes.
    fn bytes(&mut self, len: usize) -> Vec<u8> {
        let start = Instant::now();
        while self.buf.len() < len {
            assert!(
                start.elapsed() < PATIENCE,
                "only {:?}",
                String::from_utf8_lossy(&self.buf)
            );
            self.fill();
        }
        self.buf.drain(..len).collect()
    }

    /// The next line, without its `\r\n` (which must be there).
    fn line(&mut self) -> String {
        let start = Instant::now();
        loop {
            if let Some(i) = self.buf.windows(2).position(|w| w == b"\r\n") {
                let l: Vec<u8> = self.buf.drain(..i + 2).collect();
                return String::from_utf8(l[..i].to_vec()).unwrap();
            }
            assert!(
                start.elapsed() < PATIENCE,
                "no line; have {:?}",
                String::from_utf8_lossy(&self.buf)
            );
            self.fill();
        }
    }

    /// Sends `line` and returns the reply lines after its echo, `n` of them.
    fn ask(&mut self, line: &str, n: usize) -> Vec<String> {
        self.send(line);
        assert_eq!(self.line(), format!("RAW: '{}'", line.trim()));
        (0..n).map(|_| self.line()).collect()
    }

    /// Reads for a while and forgets it (replies to the last keep-alive `GET`s).
    fn drain(&mut self) {
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(150) {
            self.fill();
        }
        self.buf.clear();
    }

    /// Keeps the dead-man fed with `GET` every `every` until a line starting with `word`
    /// arrives; returns it and the `ANGLES` seen on the way.
    fn feed_until(&mut self, word: &str, every: Duration) -> (String, Vec<String>) {
        let start = Instant::now();
        let mut angles = Vec::new();
        let mut last = Instant::now();
        loop {
            assert!(start.elapsed() < PATIENCE, "never got {word}");
            if last.elapsed() >= every {
                self.send("GET");
                last = Instant::now();
            }
            self.fill();
            while let Some(i) = self.buf.windows(2).position(|w| w == b"\r\n") {
                let l: Vec<u8> = self.buf.drain(..i + 2).collect();
                let l = String::from_utf8(l[..i].to_vec()).unwrap();
                if l.starts_with(word) {
                    return (l, angles);
                }
                if l.starts_with("ANGLES") {
                    angles.push(l);
                }
            }
        }
    }
}

/// The original firmware's pulse: round(102 + 410/180 (angle + 90)) counts of 4096.
fn counts(deg: f64) -> u16 {
    (102.0 + 410.0 / 180.0 * (deg + 90.0)).round() as u16
}

fn deg_of(count: u16) -> f64 {
    (f64::from(count) - 102.0) * 180.0 / 410.0 - 90.0
}

fn angles_of(line: &str, word: &str) -> [f64; 6] {
    let v: Vec<f64> = line
        .strip_prefix(word)
        .unwrap()
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    <[f64; 6]>::try_from(v).unwrap()
}

/// `LIMITS speed_dps=.. accel_dps2=..`: per-channel speed and acceleration limits.
fn limits(c: &mut Client) -> ([f64; 6], [f64; 6]) {
    let l = c.ask("LIMITS", 1).remove(0);
    let field = |name: &str| -> [f64; 6] {
        let v: Vec<f64> = l
            .split_whitespace()
            .find_map(|w| w.strip_prefix(name))
            .unwrap()
            .split(',')
            .map(|s| s.parse().unwrap())
            .collect();
        <[f64; 6]>::try_from(v).unwrap()
    };
    (field("speed_dps="), field("accel_dps2="))
}

/// The fastest a channel can travel `d` deg from rest to rest within `v` and `a`, s.
fn fastest_s(d: f64, v: f64, a: f64) -> f64 {
    if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

#[test]
fn firmware_avr_original_commands_give_the_original_bytes() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    let exchange = |c: &mut Client, sent: &[u8], reply: &str| {
        c.port.write_all(sent).unwrap();
        c.port.flush().unwrap();
        assert_eq!(
            String::from_utf8(c.bytes(reply.len())).unwrap(),
            reply,
            "reply to {:?}",
            String::from_utf8_lossy(sent)
        );
    };
    // The transcript of docs/firmware.md, byte for byte.
    exchange(
        &mut c,
        b"GET\n",
        "RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n",
    );
    exchange(
        &mut c,
        b"SET 10 0 0 0 0 0\r\n",
        "RAW: 'SET 10 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n",
    );
    exchange(
        &mut c,
        b"SET 1.5 2 3 4 5 6\n",
        "RAW: 'SET 1.5 2 3 4 5 6'\r\nCOUNT=1\r\nERR BAD_FORMAT\r\n",
    );
    exchange(
        &mut c,
        b"SET 0 0 0 0 0\n",
        "RAW: 'SET 0 0 0 0 0'\r\nCOUNT=5\r\nERR BAD_FORMAT\r\n",
    );
    exchange(
        &mut c,
        b"SET\n",
        "RAW: 'SET'\r\nCOUNT=-1\r\nERR BAD_FORMAT\r\n",
    );
    exchange(&mut c, b"  \t \n", "RAW: ''\r\nERR UNKNOWN_CMD\r\n");
    exchange(&mut c, b"get\n", "RAW: 'get'\r\nERR UNKNOWN_CMD\r\n");
    exchange(
        &mut c,
        b"  GETX  \n",
        "RAW: 'GETX'\r\nANGLES 10.0 0.0 0.0 0.0 0.0 0.0\r\n",
    );
    // Extra tokens are ignored; 16-bit wrap (70000 is 4464) and the silent clamp to 90.
    exchange(
        &mut c,
        b"SET 10 0 0 0 0 0 0\n",
        "RAW: 'SET 10 0 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n",
    );
    // Near the limit first (a timed move, new), so that the clamped SET is short.
    let r = c.ask("MOVE 0 88 0 0 0 0 0", 1);
    assert!(r[0].starts_with("MOVING "), "{r:?}");
    c.feed_until("DONE", Duration::from_millis(100));
    c.drain();
    exchange(
        &mut c,
        b"SET 70000 0 0 0 0 0\n",
        "RAW: 'SET 70000 0 0 0 0 0'\r\nCOUNT=6\r\nREADY\r\n",
    );
    exchange(
        &mut c,
        b"GET\n",
        "RAW: 'GET'\r\nANGLES 90.0 0.0 0.0 0.0 0.0 0.0\r\n",
    );

    // SET 10 0 0 0 0 0 from rest: channel 0 steps 0..10 deg, then each other channel once,
    // 49 ms a step: (11 + 5) x 49 ms, on the PWM the chip outputs.
    let (t_set, _) = avr.event("rx", |l| l == "SET 10 0 0 0 0 0");
    let (t_ready, _) = avr.event_after("tx", t_set, |l| l == "READY");
    let took = t_ready - t_set;
    assert!(
        (16 * 49_000..16 * 49_000 + 10_000).contains(&took),
        "SET took {took} us of AVR time"
    );
    let steps: Vec<(u64, u16)> = avr
        .pwm()
        .into_iter()
        .filter(|(t, _)| (t_set..t_ready).contains(t))
        .map(|(t, w)| (t, w[0]))
        .collect();
    let widths: Vec<u16> = steps.iter().map(|s| s.1).collect();
    let want: Vec<u16> = (1..=10).map(|d| counts(f64::from(d))).collect();
    assert_eq!(widths, want, "channel 0 steps through every degree");
    for w in steps.windows(2) {
        let gap = w[1].0 - w[0].0;
        assert!((48_000..50_500).contains(&gap), "step gap {gap} us");
    }
}

#[test]
fn firmware_avr_the_driver_connects_and_moves_through_the_original_commands() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let c = config();
    let t = SerialTransport::from_config(&avr.path, &c.serial).unwrap();
    // A host that knows only the original protocol (today's with protocol = "original", or the
    // original Python host): our firmware is a superset.
    let mut settings = BusSettings::from_config(&c);
    settings.protocol = visarm::config::Protocol::Original;
    let mut bus = ServoBus::open(t, settings).unwrap();
    assert!(
        bus.banner_seen(),
        "the board reset on open and printed READY"
    );
    assert_eq!(bus.pose(), Some([0; 6]));
    let plan = Gate::from_config(&c)
        .plan(
            &Target {
                joints_deg: [6.0, -4.0, 5.0, 0.0, -3.0],
                gripper_deg: Some(4.0),
            },
            bus.pose().as_ref(),
        )
        .unwrap();
    let report = bus.move_to(&plan).unwrap();
    assert!(report.completed, "{report:?}");
    let pose = report.pose;
    assert_eq!(bus.get().unwrap(), pose.map(f64::from));
    avr.flushed();
    // The chip outputs the pulses of the pose the driver read back.
    let last = avr.pwm().last().unwrap().1;
    assert_eq!(last, pose.map(|a| counts(f64::from(a))));
    // Only SET and GET went out (the original protocol).
    for (_, line) in events(&avr.log(), "rx") {
        assert!(line == "GET" || line.starts_with("SET "), "{line}");
    }
}

#[test]
fn firmware_avr_hello_says_version_chip_and_reset_cause() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    let hello = c.ask("HELLO", 1).remove(0);
    assert!(hello.starts_with("HELLO visarm "), "{hello}");
    let words: Vec<&str> = hello.split_whitespace().collect();
    assert!(words.contains(&"pca9685=ok"), "{hello}");
    assert!(
        words.contains(&"reset=external"),
        "opening the port: {hello}"
    );
    assert!(words.contains(&"proto=1"), "{hello}");
    avr.flushed();
    // 50 Hz: prescale round(25 MHz / (4096 x 50)) - 1, set on the chip
    assert!(
        events(&avr.log(), "pca")
            .iter()
            .any(|(_, e)| e == "prescale 121"),
        "{:?}",
        avr.log()
    );
    // A brownout: the board starts again and says so.
    avr.signal("-USR1");
    assert_eq!(c.line(), "READY");
    let hello = c.ask("HELLO", 1).remove(0);
    assert!(hello.contains(" reset=brown-out "), "{hello}");
    assert_eq!(
        c.ask("GET", 1),
        ["ANGLES 0.0 0.0 0.0 0.0 0.0 0.0"],
        "after a reset every channel is at 0"
    );
}

#[test]
fn firmware_avr_without_a_pca9685_says_so_and_still_answers() {
    let Some(avr) = Avr::spawn(&["--no-pca"]) else {
        return;
    };
    let mut c = avr.client();
    let hello = c.ask("HELLO", 1).remove(0);
    assert!(hello.contains(" pca9685=missing "), "{hello}");
    assert_eq!(c.ask("SET 1 0 0 0 0 0", 2), ["COUNT=6", "READY"]);
    assert_eq!(c.ask("GET", 1), ["ANGLES 1.0 0.0 0.0 0.0 0.0 0.0"]);
    avr.flushed();
    assert!(avr.pwm().is_empty(), "no chip, no PWM");
}

#[test]
fn firmware_avr_a_timed_move_arrives_together_within_the_limits() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    let (v, a) = limits(&mut c);
    let servo_max = config().sim.unwrap().arm.servo_speed_deg_per_s;
    assert!(v.iter().all(|&s| s > 0.0 && s <= servo_max), "{v:?}");
    let target = [40.0, -30.5, 20.0, 10.0, -10.0, 35.0];
    let line = format!("MOVE 300 {}", target.map(|x| x.to_string()).join(" "));
    let moving = c.ask(&line, 1).remove(0);
    let planned_ms: u64 = moving.strip_prefix("MOVING ").unwrap().parse().unwrap();
    let fastest = (0..6)
        .map(|i| fastest_s(f64::abs(target[i]), v[i], a[i]))
        .fold(0.0, f64::max);
    assert!(
        planned_ms as f64 >= fastest * 1000.0 - 1.0 && planned_ms.is_multiple_of(FRAME_US / 1000),
        "planned {planned_ms} ms, the slowest channel needs {fastest} s"
    );
    let (done, seen) = c.feed_until("DONE", Duration::from_millis(80));
    assert_eq!(
        done, "DONE 40.0 -30.5 20.0 10.0 -10.0 35.0",
        "arrived where asked"
    );
    // GET during the move: interpolated angles, between start and target
    let between = seen
        .iter()
        .map(|l| angles_of(l, "ANGLES"))
        .filter(|q| q[0] > 0.5 && q[0] < 39.5)
        .count();
    assert!(between >= 2, "GETs during the move: {seen:?}");

    let (t0, _) = avr.event("rx", |l| l == line);
    let (t_done, _) = avr.event("tx", |l| l.starts_with("DONE"));
    let trace: Vec<(u64, [u16; 6])> = avr.pwm().into_iter().filter(|(t, _)| *t > t0).collect();
    let end = *trace.last().unwrap();
    assert_eq!(end.1, target.map(counts), "the chip's final pulses");
    let planned_us = planned_ms * 1000;
    // On time: DONE after the frame at the planned end (it may wait behind a keep-alive's
    // reply on the wire), no PWM update after it; the last one near the end (the final pulse
    // can be reached a frame early: a count is 0.44 deg).
    assert!(
        t_done >= t0 + planned_us && t_done <= t0 + planned_us + FRAME_US + 150 * BYTE_US,
        "DONE {} us after the command, planned {planned_us}",
        t_done - t0
    );
    assert!(
        end.0 <= t0 + planned_us + FRAME_US && end.0 as f64 >= t0 as f64 + 0.8 * planned_us as f64,
        "last PWM update {} us after the command, planned {planned_us}",
        end.0 - t0
    );
    // Together: each channel reaches its final pulse (and stays) near the planned end.
    let mut arrivals = Vec::new();
    for ch in 0..6 {
        let arrive = trace
            .iter()
            .rev()
            .take_while(|(_, w)| w[ch] == end.1[ch])
            .last()
            .unwrap()
            .0;
        arrivals.push(arrive - t0);
    }
    let spread = arrivals.iter().max().unwrap() - arrivals.iter().min().unwrap();
    eprintln!(
        "timed move: planned {planned_ms} ms, arrivals (us after the command) {arrivals:?}, spread {spread} us"
    );
    for (ch, &t) in arrivals.iter().enumerate() {
        assert!(
            t as f64 >= 0.8 * planned_us as f64,
            "channel {ch} arrived at {t} us of {planned_us}: not together"
        );
    }
    // Within the limits on the chip's output: speed over 100 ms, acceleration over 200 ms
    // windows (the pulse is quantised to 0.44 deg: one count of slack per window).
    let at = |t: u64, ch: usize| -> f64 {
        let w = trace
            .iter()
            .take_while(|(tt, _)| *tt <= t)
            .last()
            .map(|x| x.1[ch])
            .unwrap_or(counts(0.0));
        deg_of(w)
    };
    let count_deg = 180.0 / 410.0;
    for ch in 0..6 {
        let mut t = t0;
        while t + 100_000 <= end.0 {
            let speed = (at(t + 100_000, ch) - at(t, ch)).abs() / 0.1;
            assert!(
                speed <= v[ch] + 2.0 * count_deg / 0.1,
                "channel {ch}: {speed} deg/s at {} us, limit {}",
                t - t0,
                v[ch]
            );
            t += FRAME_US;
        }
        let mut t = t0;
        while t + 400_000 <= end.0 + 200_000 {
            let v1 = (at(t + 200_000, ch) - at(t, ch)) / 0.2;
            let v2 = (at(t + 400_000, ch) - at(t + 200_000, ch)) / 0.2;
            let acc = (v2 - v1).abs() / 0.2;
            assert!(
                acc <= a[ch] + 4.0 * count_deg / 0.2 / 0.2,
                "channel {ch}: {acc} deg/s^2 at {} us, limit {}",
                t - t0,
                a[ch]
            );
            t += FRAME_US;
        }
    }
}

#[test]
fn firmware_avr_limits_hold_when_the_host_asks_for_more() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    let (v, a) = limits(&mut c);
    avr.flushed();
    let boot_pwm = avr.pwm().len();
    // Out of the servo range: refused, nothing moves.
    assert_eq!(c.ask("MOVE 100 90.5 0 0 0 0 0", 1), ["ERR RANGE"]);
    assert_eq!(c.ask("MOVE 100 9.25 0 0 0 0 0", 1), ["ERR BAD_FORMAT"]);
    assert_eq!(c.ask("MOVE 100 9 0 0 0 0", 1), ["ERR BAD_FORMAT"]);
    avr.flushed();
    assert_eq!(avr.pwm().len(), boot_pwm, "refused: nothing moved");
    // 90 deg of base in 100 ms: far faster than the base may go.
    let moving = c.ask("MOVE 100 90 0 0 0 0 0", 1).remove(0);
    let planned_ms: u64 = moving.strip_prefix("MOVING ").unwrap().parse().unwrap();
    let fastest_ms = fastest_s(90.0, v[0], a[0]) * 1000.0;
    assert!(
        planned_ms as f64 >= fastest_ms,
        "planned {planned_ms} ms, the base needs {fastest_ms}"
    );
    c.feed_until("DONE", Duration::from_millis(80));
    let (t0, _) = avr.event("rx", |l| l == "MOVE 100 90 0 0 0 0 0");
    let trace: Vec<(u64, u16)> = avr
        .pwm()
        .into_iter()
        .filter(|(t, _)| *t > t0)
        .map(|(t, w)| (t, w[0]))
        .collect();
    let (t_end, w_end) = *trace.last().unwrap();
    assert_eq!(w_end, counts(90.0));
    let took_us = t_end - t0;
    // The last half count (0.22 deg) at the limit's deceleration takes sqrt(2 d / a).
    let last_half_count_ms = (2.0 * 0.5 * (180.0 / 410.0) / a[0]).sqrt() * 1000.0;
    assert!(
        took_us as f64 >= (fastest_ms - last_half_count_ms) * 1000.0,
        "the chip reached 90 deg after {took_us} us; the limits allow no less than {fastest_ms} ms"
    );
    let (t_done, _) = avr.event("tx", |l| l.starts_with("DONE"));
    assert!(
        t_done - t0 >= planned_ms * 1000,
        "DONE before the planned end"
    );
    // The fastest frame-to-frame step stays within the speed limit (and one count). The
    // firmware samples its profile at whole frames after the MOVE and writes each when its
    // loop next sees millis() reach that frame, up to a couple of ms late (millis lags, a
    // reply is being printed): the step is judged over the frames between two writes, not
    // over the write stamps, whose jitter made a 20 ms frame look 18.2 ms long (1 run in 12).
    let count_deg = 180.0 / 410.0;
    for w in trace.windows(2) {
        let dt_us = w[1].0 - w[0].0;
        let frames = (dt_us as f64 / FRAME_US as f64).round().max(1.0);
        let frame_s = frames * FRAME_US as f64 / 1e6;
        let step = (deg_of(w[1].1) - deg_of(w[0].1)).abs();
        assert!(
            step <= v[0] * frame_s + count_deg,
            "{step} deg in {frames} frame(s) ({dt_us} us between the writes), limit {} deg/s",
            v[0]
        );
    }
    // And each write comes at or after its frame, never early.
    for (t, _) in &trace {
        let since_us = t - t0;
        let late_us = since_us % FRAME_US;
        assert!(
            since_us >= FRAME_US && late_us <= FRAME_US / 2,
            "a write {since_us} us after the MOVE is {late_us} us off its frame"
        );
    }
}

#[test]
fn firmware_avr_stop_halts_within_one_frame_and_says_where() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    let moving = c.ask("MOVE 2000 80 -40 0 0 0 0", 1).remove(0);
    assert_eq!(moving, "MOVING 2000");
    // Mid-move (fed meanwhile), then STOP.
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(700) {
        c.send("GET");
        std::thread::sleep(Duration::from_millis(100));
    }
    c.send("STOP");
    let (stopped, _) = c.feed_until("STOPPED", Duration::from_secs(10));
    let q = angles_of(&stopped, "STOPPED");
    assert!(q[0] > 1.0 && q[0] < 79.0, "halted mid-move: {stopped}");
    // Nothing more moves: wait past the planned end.
    std::thread::sleep(Duration::from_millis(1_600));
    assert_eq!(
        c.ask("GET", 1),
        [format!("ANGLES{}", &stopped["STOPPED".len()..])]
    );
    let (t_stop, _) = avr.event("rx", |l| l == "STOP");
    let (t_reply, _) = avr.event("tx", |l| l.starts_with("STOPPED"));
    let latency = t_reply - t_stop;
    let after: Vec<_> = avr.pwm().into_iter().filter(|(t, _)| *t > t_stop).collect();
    let halted_us = after.last().map(|(t, _)| t - t_stop).unwrap_or(0);
    eprintln!(
        "STOP: halt written to the chip {halted_us} us and the STOPPED reply {latency} us of AVR time after the command's last byte; PWM updates after it: {after:?}"
    );
    // Within one frame and the reply line (RAW echo + STOPPED, 50 bytes) on the wire.
    assert!(
        latency <= FRAME_US + 50 * BYTE_US,
        "STOPPED {latency} us after STOP"
    );
    // A frame already being written when STOP arrived may still land; then the halt itself.
    for (t, _) in &after {
        assert!(
            *t - t_stop <= FRAME_US,
            "the PWM changed {} us after STOP: {after:?}",
            t - t_stop
        );
    }
    let last = avr.pwm().last().unwrap().1;
    assert_eq!(last, q.map(counts), "the chip holds the reported angles");
}

#[test]
fn firmware_avr_the_dead_man_stops_a_move_when_the_host_goes_silent() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    let hello = c.ask("HELLO", 1).remove(0);
    let deadman_ms: u64 = hello
        .split_whitespace()
        .find_map(|w| w.strip_prefix("deadman_ms="))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(c.ask("MOVE 3000 60 0 0 0 0 0", 1), ["MOVING 3000"]);
    // Silence.
    let halted = c.line();
    let q = angles_of(&halted, "DEADMAN");
    assert!(q[0] > 0.0 && q[0] < 60.0, "halted on the way: {halted}");
    let (t_move, _) = avr.event("rx", |l| l.starts_with("MOVE"));
    let (t_halt, _) = avr.event("tx", |l| l.starts_with("DEADMAN"));
    let after = t_halt - t_move;
    eprintln!("dead-man: halted {after} us after the last line, timeout {deadman_ms} ms");
    assert!(
        after >= deadman_ms * 1000 && after <= deadman_ms * 1000 + FRAME_US,
        "halted {after} us after the last line"
    );
    std::thread::sleep(Duration::from_millis(300));
    let last = *avr.pwm().last().unwrap();
    assert!(last.0 <= t_halt, "no PWM update after the halt");
    assert_eq!(last.1, q.map(counts));
}

#[test]
fn firmware_avr_simulated_time_never_runs_ahead_of_the_wall_clock() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    // A SET of (11 + 5) x 49 ms: between the host's send and its reading READY, the AVR may
    // live through no more time than the wall clock did (the harness may lag, by at most its
    // LAG_MS of 10 ms before it drops the lag, but never leads), so the firmware can never
    // look faster than it is, however loaded the machine.
    let sent = Instant::now();
    assert_eq!(c.ask("SET 10 0 0 0 0 0", 2), ["COUNT=6", "READY"]);
    let wall_us = sent.elapsed().as_micros() as u64;
    let (t_rx, _) = avr.event("rx", |l| l == "SET 10 0 0 0 0 0");
    let (t_ready, _) = avr.event_after("tx", t_rx, |l| l == "READY");
    let avr_us = t_ready - t_rx;
    eprintln!("SET: {avr_us} us of AVR time within {wall_us} us of wall time");
    assert!(avr_us >= 16 * 49_000, "never faster than the original");
    assert!(
        avr_us <= wall_us + 10_000,
        "the AVR lived {avr_us} us while the wall clock moved {wall_us} us"
    );
}

#[test]
fn firmware_avr_a_set_reads_nothing_and_the_ring_keeps_63_bytes() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let mut c = avr.client();
    // docs/firmware.md: 25 GETs (100 bytes) sent during a move give 15 replies: the receive
    // ring holds 63 bytes, 15 whole "GET\n" and a "GET" still waiting for its newline.
    c.send("SET 10 0 0 0 0 0");
    assert_eq!(c.line(), "RAW: 'SET 10 0 0 0 0 0'");
    assert_eq!(c.line(), "COUNT=6");
    c.port.write_all(&b"GET\n".repeat(25)).unwrap();
    c.port.flush().unwrap();
    assert_eq!(c.line(), "READY", "nothing is answered during the SET");
    for _ in 0..15 {
        assert_eq!(c.line(), "RAW: 'GET'");
        assert_eq!(c.line(), "ANGLES 10.0 0.0 0.0 0.0 0.0 0.0");
    }
    // The 16th GET waits for its newline; the other nine were lost.
    c.send("");
    assert_eq!(c.line(), "RAW: 'GET'");
    assert_eq!(c.line(), "ANGLES 10.0 0.0 0.0 0.0 0.0 0.0");
    c.send("HELLO");
    assert_eq!(c.line(), "RAW: 'HELLO'", "nothing else was left over");
}

/// The probe script both builds of our firmware answer: each line with the number of reply
/// lines after its echo. Everything is sent while the firmware is idle (or, for the busy
/// refusals, back to back with a short move), and every move is shorter than the dead-man, so
/// the replies are the same bytes whatever the host's timing.
const PROBE: &[(&str, usize)] = &[
    ("HELLO", 1),
    ("LIMITS", 1),
    ("GET", 1),
    ("SET 10 0 0 0 0 0", 2),
    ("GET", 1),
    ("MOVE 0 5 0 0 0 0 0", 2),
    ("MOVE 100 5 2.5 -1.5 3 -4 0.5", 2),
    ("GET", 1),
    ("SET 1 2 3 4 5 6", 2),
    ("GET", 1),
    ("STOP", 1),
    ("MOVE 100 90.5 0 0 0 0 0", 1),
    ("MOVE 100 9.25 0 0 0 0 0", 1),
    ("MOVE 100 9 0 0 0 0", 1),
    ("MOVE 100 1 2 3 4 5 6 7", 1),
    ("MOVE 70000 1 0 0 0 0 0", 1),
    ("MOVE -5 1 0 0 0 0 0", 1),
    ("MOVE 7.5 1 0 0 0 0 0", 1),
    ("MOVE 0 +1 -0.0 0 0 0 0", 2),
    ("STOPX", 1),
    ("hello", 1),
    ("MOVEX 1", 1),
    ("  \t ", 1),
    ("SET 1.5 2 3 4 5 6", 2),
    ("SET", 2),
    ("SET 0 0 0 0 0", 2),
    ("HELLO", 1),
];

/// Runs [`PROBE`] on the firmware behind `path` (opening it resets the board) and returns
/// every byte it printed, the banner first, then a move the host leaves to the dead-man.
fn probe(path: &str) -> (String, String) {
    let port = serialport::new(path, 115_200)
        .timeout(Duration::from_millis(20))
        .open_native()
        .expect("open the pty");
    let mut c = Client {
        port,
        buf: Vec::new(),
    };
    let mut out = String::new();
    let line = |c: &mut Client, out: &mut String| {
        let l = c.line();
        out.push_str(&l);
        out.push_str("\r\n");
    };
    line(&mut c, &mut out);
    for (l, n) in PROBE {
        c.send(l);
        for _ in 0..=*n {
            line(&mut c, &mut out);
        }
    }
    // Busy: a move, and while it runs another move and a SET, both refused, then its DONE.
    c.port
        .write_all(b"MOVE 0 0 0 0 0 0 0\nMOVE 0 1 0 0 0 0 0\nSET 0 0 0 0 0 0\n")
        .unwrap();
    for _ in 0..7 {
        line(&mut c, &mut out);
    }
    // A long echo: the line is kept to its first 96 bytes.
    c.send(&format!("GET{}", "x".repeat(120)));
    line(&mut c, &mut out);
    line(&mut c, &mut out);
    // The dead-man: where the halt lands depends on the ms the firmware sees, so it is
    // compared apart, within a few tenths.
    c.send("MOVE 3000 20 0 0 0 0 0");
    line(&mut c, &mut out);
    line(&mut c, &mut out);
    let deadman = c.line();
    (out, deadman)
}

#[test]
fn firmware_avr_and_its_model_print_the_same_bytes_on_a_probe_script() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let model = crate::support::Device::spawn(1.0, &["--firmware", "visarm"]);
    let (from_avr, avr_deadman) = probe(&avr.path);
    let (from_model, model_deadman) = probe(&model.path);
    let a: Vec<&str> = from_avr.split("\r\n").collect();
    let m: Vec<&str> = from_model.split("\r\n").collect();
    for (i, (x, y)) in a.iter().zip(&m).enumerate() {
        assert_eq!(x, y, "line {i} differs: AVR {x:?}, model {y:?}");
    }
    assert_eq!(from_avr, from_model, "the same bytes");
    assert!(
        from_avr.contains("ERR BUSY") && from_avr.contains("MOVING 240"),
        "{from_avr}"
    );
    let qa = angles_of(&avr_deadman, "DEADMAN");
    let qm = angles_of(&model_deadman, "DEADMAN");
    assert!(
        (qa[0] - qm[0]).abs() <= 0.3 && qa[1..] == qm[1..],
        "dead-man halts: AVR {avr_deadman}, model {model_deadman}"
    );
    // The config's constants are the firmware's own.
    let c = config();
    let limits = format!(
        "LIMITS speed_dps={} accel_dps2={} min=-90.0 max=90.0",
        c.firmware.speed_deg_per_s.map(|v| v.to_string()).join(","),
        c.firmware.accel_deg_per_s2.map(|v| v.to_string()).join(",")
    );
    assert!(
        from_avr.contains(&limits),
        "[firmware] in the config: {limits}\n{from_avr}"
    );
    let hello = format!(
        " frame_ms={} deadman_ms={} ",
        c.firmware.frame_ms, c.firmware.deadman_ms
    );
    assert!(from_avr.contains(&hello), "{hello}");
}

#[test]
fn firmware_avr_the_driver_says_hello_moves_timed_and_stops_with_stop() {
    let Some(avr) = Avr::spawn(&[]) else { return };
    let c = config();
    let t = SerialTransport::from_config(&avr.path, &c.serial).unwrap();
    // The shipped settings ask HELLO on connect.
    let mut bus = ServoBus::open(t, BusSettings::from_config(&c)).unwrap();
    assert_eq!(bus.firmware().to_string(), "visarm 0.1.0");
    let gate = Gate::from_config(&c);
    let target = |q0: f64| Target {
        joints_deg: [q0, 0.0, 0.0, 0.0, 0.0],
        gripper_deg: Some(0.0),
    };
    // A whole move: one MOVE, arriving where asked.
    let plan = gate.plan(&target(10.0), bus.pose().as_ref()).unwrap();
    let report = bus.move_to(&plan).unwrap();
    assert!(report.completed, "{report:?}");
    assert_eq!(report.sent, [plan.timed().line()]);
    // A long one, stopped from another thread a while in.
    let plan = gate.plan(&target(80.0), bus.pose().as_ref()).unwrap();
    let stop = bus.stop_handle();
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(400));
        stop.request_stop();
    });
    let report = bus.move_to(&plan).unwrap();
    stopper.join().unwrap();
    assert!(report.stopped && !report.completed, "{report:?}");
    let host_ms = report.stop_latency_ms.unwrap();
    let pose = bus.last_angles().unwrap();
    assert!(
        pose[0] > 11.0 && pose[0] < 79.0,
        "halted mid-move: {pose:?}"
    );
    avr.flushed();
    let (t_stop, _) = avr.event("rx", |l| l == "STOP");
    let (t_reply, _) = avr.event("tx", |l| l.starts_with("STOPPED"));
    eprintln!(
        "driver STOP on the AVR: {} us of AVR time from STOP to STOPPED; {host_ms} ms from the driver's last look before the request to the reply, host clock",
        t_reply - t_stop
    );
    assert!(t_reply - t_stop <= FRAME_US + 50 * BYTE_US);
    assert_eq!(
        avr.pwm().last().unwrap().1,
        pose.map(counts),
        "the chip holds it"
    );
    // Only our words went out, and one STOP.
    let rx: Vec<String> = events(&avr.log(), "rx").into_iter().map(|e| e.1).collect();
    assert_eq!(rx.iter().filter(|l| *l == "STOP").count(), 1);
    assert!(
        rx.iter()
            .all(|l| l == "GET" || l == "HELLO" || l == "STOP" || l.starts_with("MOVE ")),
        "{rx:?}"
    );
}
