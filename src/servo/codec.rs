//! The original firmware's ASCII dialect, with no I/O: encoding `SET`/`GET`, framing the byte
//! stream into lines (the framer owns the partial line, so a read that ends mid-line or a
//! time-out never corrupts the next reply) and parsing every line the firmware can print.

/// Servo channels of the PCA9685 that the firmware drives.
pub const CHANNELS: usize = 6;

/// Integer servo degrees, one per channel, as the firmware accepts them.
pub type ServoDeg = [i32; CHANNELS];

/// A servo channel, 0..[`CHANNELS`], checked when it is made: picking a channel's value out of a
/// per-channel array with it cannot fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Channel(u8);

impl Channel {
    pub const ALL: [Channel; CHANNELS] = [
        Channel(0),
        Channel(1),
        Channel(2),
        Channel(3),
        Channel(4),
        Channel(5),
    ];

    /// `None` beyond the last channel.
    pub fn new(number: u8) -> Option<Channel> {
        (usize::from(number) < CHANNELS).then_some(Channel(number))
    }

    pub fn index(self) -> usize {
        usize::from(self.0)
    }

    /// This channel's entry of a per-channel array.
    pub fn of<T: Copy>(self, values: &[T; CHANNELS]) -> T {
        let [a, b, c, d, e, f] = *values;
        match self.0 {
            0 => a,
            1 => b,
            2 => c,
            3 => d,
            4 => e,
            _ => f,
        }
    }

    /// This channel's slot of a per-channel array.
    pub fn slot<T>(self, values: &mut [T; CHANNELS]) -> &mut T {
        let [a, b, c, d, e, f] = values;
        match self.0 {
            0 => a,
            1 => b,
            2 => c,
            3 => d,
            4 => e,
            _ => f,
        }
    }
}

/// One `SET` the firmware may be sent. Only the safety gate builds these (the constructor is
/// private to `servo`), so nothing it has not checked can be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetCommand {
    servo_deg: ServoDeg,
}

impl SetCommand {
    pub(in crate::servo) fn new(servo_deg: ServoDeg) -> Self {
        SetCommand { servo_deg }
    }

    pub fn servo_deg(&self) -> ServoDeg {
        self.servo_deg
    }

    /// The line without its terminator, as the firmware echoes it (`SET 10 0 0 0 0 0`).
    pub fn line(&self) -> String {
        let [a, b, c, d, e, f] = self.servo_deg;
        format!("SET {a} {b} {c} {d} {e} {f}")
    }
}

/// The bytes of a `SET` request.
pub fn encode_set(command: &SetCommand) -> Vec<u8> {
    let mut line = command.line();
    line.push('\n');
    line.into_bytes()
}

/// The line of a `GET` request, without its terminator.
pub const GET_LINE: &str = "GET";

/// The bytes of a `GET` request.
pub fn encode_get() -> Vec<u8> {
    b"GET\n".to_vec()
}

/// One line printed by the firmware.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// `RAW: '<line>'`: the echo of a received, trimmed line.
    Raw(String),
    /// `COUNT=<n>`: how many integers a `SET` parsed (sscanf's result, so -1 is possible).
    Count(i32),
    /// `READY`: the boot banner, or the end of a `SET`'s motion.
    Ready,
    /// `ANGLES a0 .. a5`: the last commanded angles, one decimal each.
    Angles([f64; CHANNELS]),
    /// `ERR BAD_FORMAT`: a `SET` without six integers.
    ErrBadFormat,
    /// `ERR UNKNOWN_CMD`: neither `SET` nor `GET`.
    ErrUnknownCmd,
    /// Anything else: line noise, a garbled reply.
    Garbled(String),
}

/// Parses one line (without its terminator).
pub fn parse_line(line: &str) -> Reply {
    if let Some(rest) = line.strip_prefix("RAW: '")
        && let Some(inner) = rest.strip_suffix('\'')
    {
        return Reply::Raw(inner.to_string());
    }
    if let Some(n) = line.strip_prefix("COUNT=")
        && let Ok(n) = n.parse::<i32>()
    {
        return Reply::Count(n);
    }
    match line {
        "READY" => return Reply::Ready,
        "ERR BAD_FORMAT" => return Reply::ErrBadFormat,
        "ERR UNKNOWN_CMD" => return Reply::ErrUnknownCmd,
        _ => {}
    }
    if let Some(rest) = line.strip_prefix("ANGLES ")
        && let Some(angles) = parse_angles(rest)
    {
        return Reply::Angles(angles);
    }
    Reply::Garbled(line.to_string())
}

/// Six numbers with exactly one decimal each, separated by single spaces, within ±90.
pub(crate) fn parse_angles(text: &str) -> Option<[f64; CHANNELS]> {
    let parts: Vec<&str> = text.split(' ').collect();
    if parts.len() != CHANNELS {
        return None;
    }
    let mut out = [0.0; CHANNELS];
    for (slot, part) in out.iter_mut().zip(parts) {
        let (int, frac) = part.split_once('.')?;
        let digits = int.strip_prefix('-').unwrap_or(int);
        let well_formed = !digits.is_empty()
            && digits.bytes().all(|b| b.is_ascii_digit())
            && frac.len() == 1
            && frac.bytes().all(|b| b.is_ascii_digit());
        if !well_formed {
            return None;
        }
        let v: f64 = part.parse().ok()?;
        if v.abs() > 90.0 {
            return None;
        }
        *slot = v;
    }
    Some(out)
}

/// Splits a byte stream into lines ending in `\n` or `\r` (the firmware sends `\r\n`), skipping
/// empty lines. The partial line stays here between reads; an overlong line (noise) is cut at
/// `max_line_bytes` and reported as it is, so it cannot grow without bound.
#[derive(Debug, Clone)]
pub struct LineFramer {
    partial: Vec<u8>,
    max_line_bytes: usize,
}

impl LineFramer {
    pub fn new(max_line_bytes: usize) -> Self {
        LineFramer {
            partial: Vec::new(),
            max_line_bytes: max_line_bytes.max(1),
        }
    }

    /// Feeds bytes, returns the lines they complete (lossy UTF-8, terminators removed).
    pub fn push(&mut self, bytes: &[u8]) -> Vec<String> {
        let mut lines = Vec::new();
        for &b in bytes {
            if b == b'\n' || b == b'\r' {
                self.finish_line(&mut lines);
            } else {
                self.partial.push(b);
                if self.partial.len() >= self.max_line_bytes {
                    self.finish_line(&mut lines);
                }
            }
        }
        lines
    }

    fn finish_line(&mut self, lines: &mut Vec<String>) {
        if !self.partial.is_empty() {
            lines.push(String::from_utf8_lossy(&self.partial).into_owned());
            self.partial.clear();
        }
    }

    /// Bytes of an unfinished line held back.
    pub fn pending(&self) -> usize {
        self.partial.len()
    }

    /// Forgets any partial line (after a reconnect or a drain).
    pub fn clear(&mut self) {
        self.partial.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodes_set_and_get_golden() {
        assert_eq!(
            encode_set(&SetCommand::new([10, 0, 0, 0, 0, 0])),
            b"SET 10 0 0 0 0 0\n"
        );
        assert_eq!(
            encode_set(&SetCommand::new([-90, 90, -5, 3, -10, 35])),
            b"SET -90 90 -5 3 -10 35\n"
        );
        assert_eq!(encode_get(), b"GET\n");
        assert_eq!(
            SetCommand::new([1, 2, 3, 4, 5, 6]).line(),
            "SET 1 2 3 4 5 6"
        );
    }

    #[test]
    fn parses_every_reference_line() {
        assert_eq!(parse_line("READY"), Reply::Ready);
        assert_eq!(parse_line("RAW: 'GET'"), Reply::Raw("GET".into()));
        assert_eq!(
            parse_line("RAW: 'SET 1.5 2 3 4 5 6'"),
            Reply::Raw("SET 1.5 2 3 4 5 6".into())
        );
        assert_eq!(parse_line("RAW: ''it''"), Reply::Raw("'it'".into()));
        assert_eq!(parse_line("COUNT=6"), Reply::Count(6));
        assert_eq!(parse_line("COUNT=1"), Reply::Count(1));
        assert_eq!(parse_line("COUNT=-1"), Reply::Count(-1));
        assert_eq!(parse_line("ERR BAD_FORMAT"), Reply::ErrBadFormat);
        assert_eq!(parse_line("ERR UNKNOWN_CMD"), Reply::ErrUnknownCmd);
        assert_eq!(
            parse_line("ANGLES 90.0 -90.0 0.0 0.0 0.0 0.0"),
            Reply::Angles([90.0, -90.0, 0.0, 0.0, 0.0, 0.0])
        );
        assert_eq!(
            parse_line("ANGLES 0.0 0.0 0.0 0.0 -10.0 35.0"),
            Reply::Angles([0.0, 0.0, 0.0, 0.0, -10.0, 35.0])
        );
    }

    #[test]
    fn anything_else_is_garbled() {
        for line in [
            "RE#DY",
            "ready",
            "COUNT=x",
            "ANGLES 1.0 2.0",
            "ANGLES 1 2 3 4 5 6",
            "ANGLES 1.0 2.0 3.0 4.0 5.0 6.0 7.0",
            "ANGLES 91.0 0.0 0.0 0.0 0.0 0.0",
            "ANGLES 1.0 2.0 3.0 4.0 5.0 nan",
            "RAW: 'unterminated",
            "",
        ] {
            assert_eq!(parse_line(line), Reply::Garbled(line.into()), "{line:?}");
        }
    }

    #[test]
    fn framer_joins_replies_split_across_reads() {
        let mut f = LineFramer::new(256);
        assert!(f.push(b"RAW: 'SET 10").is_empty());
        assert_eq!(f.pending(), 12);
        assert_eq!(f.push(b" 0 0 0 0 0'\r"), vec!["RAW: 'SET 10 0 0 0 0 0'"]);
        // The \n of that \r\n arrives in the next read: an empty line, skipped.
        assert_eq!(f.push(b"\nCOUNT=6\r\nREA"), vec!["COUNT=6"]);
        assert_eq!(f.push(b"D"), Vec::<String>::new());
        assert_eq!(f.push(b"Y\r\n"), vec!["READY"]);
        assert_eq!(f.pending(), 0);
    }

    #[test]
    fn framer_byte_at_a_time_gives_the_same_lines() {
        let stream = b"READY\r\nRAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n";
        let mut whole = LineFramer::new(256);
        let expected = whole.push(stream);
        let mut f = LineFramer::new(256);
        let got: Vec<String> = stream.iter().flat_map(|b| f.push(&[*b])).collect();
        assert_eq!(got, expected);
        assert_eq!(got.len(), 3);
        assert_eq!(parse_line(&got[2]), Reply::Angles([0.0; 6]));
    }

    #[test]
    fn framer_cuts_noise_and_survives_invalid_utf8() {
        let mut f = LineFramer::new(8);
        let lines = f.push(b"0123456789\xff\r\n");
        assert_eq!(
            lines,
            vec!["01234567".to_string(), "89\u{fffd}".to_string()]
        );
        f.push(b"partial");
        f.clear();
        assert_eq!(f.push(b"READY\r\n"), vec!["READY"]);
    }
}
