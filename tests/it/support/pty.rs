//! The simulated device on a pseudo-terminal: spawn `visarm sim device --pty`, talk to it raw,
//! run `visarm arm` against it, read what reached the firmware.

use super::{BIN, CONFIG, PATIENCE, stderr};
use serialport::TTYPort;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A running `visarm sim device --pty`, killed on drop.
pub struct Device {
    child: Child,
    pub path: String,
    stderr: Arc<Mutex<Vec<String>>>,
    pub time_scale: f64,
}

impl Device {
    pub fn spawn(time_scale: f64, extra: &[&str]) -> Device {
        let scale = time_scale.to_string();
        let mut child = Command::new(BIN)
            .args([
                "--config",
                CONFIG,
                "sim",
                "device",
                "--pty",
                "--time-scale",
                &scale,
            ])
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn visarm sim device");
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .expect("read the pty path");
        let path = first.trim().to_string();
        assert!(
            path.starts_with("/dev/"),
            "first stdout line should be the pty path, got {first:?}"
        );
        let stderr = Arc::new(Mutex::new(Vec::new()));
        let sink = stderr.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                sink.lock().unwrap().push(line);
            }
        });
        Device {
            child,
            path,
            stderr,
            time_scale,
        }
    }

    /// The command exited 0; otherwise fail with its stderr and the device's log.
    #[allow(dead_code)]
    pub fn assert_success(&self, o: &Output) {
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}\ndevice log:\n{}",
            stderr(o),
            self.log().join("\n")
        );
    }

    /// Everything the device logged so far.
    pub fn log(&self) -> Vec<String> {
        self.stderr.lock().unwrap().clone()
    }

    /// The lines that reached the firmware, in order.
    pub fn received(&self) -> Vec<String> {
        lines_read(&self.log())
    }

    /// Checks that exactly `expected` reached the firmware from clients that have all closed
    /// the port since. The evidence that nothing more is on its way is the device's own log: it
    /// notices a hang-up only once it has read everything the client wrote before closing, and
    /// it logs every line it read before that, so once the log shows the port closed after the
    /// last open, the lines before it are all there are.
    pub fn assert_received(&self, expected: &[&str]) {
        self.wait_log("the port closed by the host after its last open", closed);
        assert_eq!(self.received(), expected, "lines that reached the firmware");
    }

    /// Checks that exactly `expected` reached the firmware before a line starting with `next`,
    /// from a client that still holds the port: `next` is the round-trip marker, a line the
    /// client sent after the ones in question and whose answer it has had (a sync `GET`, the
    /// jog's `SET`), so the device read whatever came before it.
    pub fn assert_received_before(&self, expected: &[&str], next: &str) {
        let log = self.wait_log(&format!("{} lines, then {next:?}", expected.len()), |l| {
            lines_read(l).len() > expected.len()
        });
        let got = lines_read(&log);
        let (before, after) = got.split_at(expected.len());
        assert_eq!(before, expected, "lines that reached the firmware");
        assert!(
            after[0].starts_with(next),
            "the line after {expected:?} should start with {next:?}: {got:#?}"
        );
    }

    /// Waits until the log satisfies `pred` (panics after PATIENCE).
    pub fn wait_log(&self, what: &str, pred: impl Fn(&[String]) -> bool) -> Vec<String> {
        let start = Instant::now();
        loop {
            let log = self.log();
            if pred(&log) {
                return log;
            }
            assert!(
                start.elapsed() < PATIENCE,
                "device log never showed {what}: {log:#?}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn open_raw(&self) -> Raw {
        let port = serialport::new(&self.path, 115_200)
            .timeout(Duration::from_millis(50))
            .open_native()
            .expect("open the pty");
        Raw {
            port,
            buf: Vec::new(),
        }
    }

    /// Runs `visarm arm --port <pty> --time-scale <scale> ARGS` with the shipped config.
    pub fn arm(&self, args: &[&str]) -> Output {
        self.arm_with(CONFIG, args)
    }

    /// [`Device::arm`] with the config at `config`.
    pub fn arm_with(&self, config: &str, args: &[&str]) -> Output {
        let scale = self.time_scale.to_string();
        Command::new(BIN)
            .args([
                "--config",
                config,
                "arm",
                "--port",
                &self.path,
                "--time-scale",
                &scale,
            ])
            .args(args)
            .output()
            .expect("run visarm arm")
    }
}

impl Device {
    /// Ends the device process (as when the cable is pulled) and waits for it.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        self.kill();
    }
}

/// The lines the firmware read, from the device's log.
fn lines_read(log: &[String]) -> Vec<String> {
    log.iter()
        .filter_map(|l| l.strip_prefix("rx: ").map(str::to_string))
        .collect()
}

/// The device is not connected: its last `port opened` is followed by a `port closed`.
fn closed(log: &[String]) -> bool {
    let last_open = log.iter().rposition(|l| l.contains("port opened"));
    let last_close = log
        .iter()
        .rposition(|l| l.contains("port closed by the host"));
    matches!((last_open, last_close), (Some(o), Some(c)) if c > o)
}

/// A raw client of the pty, holding unread bytes.
pub struct Raw {
    pub port: TTYPort,
    buf: Vec<u8>,
}

impl Raw {
    pub fn send(&mut self, bytes: &[u8]) {
        self.port.write_all(bytes).unwrap();
        self.port.flush().unwrap();
    }

    /// Reads until `expected.len()` bytes are there (or PATIENCE), returns exactly those bytes.
    pub fn read_exact_len(&mut self, len: usize) -> Vec<u8> {
        let start = Instant::now();
        while self.buf.len() < len && start.elapsed() < PATIENCE {
            self.fill();
        }
        let n = len.min(self.buf.len());
        self.buf.drain(..n).collect()
    }

    /// Reads until the buffer contains `needle`; returns everything up to and including it.
    pub fn read_until(&mut self, needle: &[u8]) -> Vec<u8> {
        let start = Instant::now();
        loop {
            if let Some(i) = self.buf.windows(needle.len()).position(|w| w == needle) {
                return self.buf.drain(..i + needle.len()).collect();
            }
            assert!(
                start.elapsed() < PATIENCE,
                "never got {:?}; have {:?}",
                String::from_utf8_lossy(needle),
                String::from_utf8_lossy(&self.buf)
            );
            self.fill();
        }
    }

    /// Reads whatever arrives within `window`.
    pub fn read_for(&mut self, window: Duration) -> Vec<u8> {
        let start = Instant::now();
        while start.elapsed() < window {
            self.fill();
        }
        std::mem::take(&mut self.buf)
    }

    fn fill(&mut self) {
        let mut chunk = [0u8; 512];
        match self.port.read(&mut chunk) {
            Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("read from the pty: {e}"),
        }
    }
}
