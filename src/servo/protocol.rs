//! One request to the original firmware as a pure state machine: feed it the reply lines with
//! their arrival times and it tells you whether the request is complete, failed, suspected of
//! hiding a reset, or still waiting. A `SET` is complete only on the `READY` that follows its
//! own echo and `COUNT=6`; a `READY` anywhere else, or sooner than the motion allows, is the
//! boot banner of a controller that reset.

use super::bus_error::{BusError, DeviceFault, ResetEvidence};
use super::codec::{CHANNELS, GET_LINE, Reply, SetCommand};
use super::timing::TimingModel;
use std::fmt;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    Echo,
    Count,
    Ready,
    Angles,
}

/// What a request is waiting for, for messages.
impl Stage {
    fn describe(self, is_set: bool) -> &'static str {
        match (self, is_set) {
            (Stage::Echo, true) => "the echo of SET",
            (Stage::Echo, false) => "the echo of GET",
            (Stage::Count, _) => "COUNT after SET",
            (Stage::Ready, _) => "READY at the end of the move",
            (Stage::Angles, _) => "ANGLES after GET",
        }
    }
}

/// Why a request failed.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// No complete reply before the deadline. Never a success.
    TimedOut {
        waiting_for: &'static str,
        after_ms: u64,
    },
    /// A `READY` that cannot be the end of this request: most likely the controller rebooted.
    ResetSuspected(ResetEvidence),
    /// The firmware refused the request (`ERR ...`, or `COUNT` other than 6).
    Device(String),
    /// A line that is not in the firmware's vocabulary.
    Garbled(String),
    /// A valid line out of place.
    Unexpected(String),
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::TimedOut {
                waiting_for,
                after_ms,
            } => {
                write!(f, "timed out after {after_ms} ms waiting for {waiting_for}")
            }
            Failure::ResetSuspected(e) => write!(f, "controller reset: {e}"),
            Failure::Device(m) => write!(f, "device error: {m}"),
            Failure::Garbled(l) => write!(f, "garbled reply from the device: {l:?}"),
            Failure::Unexpected(m) => write!(f, "unexpected reply from the device: {m}"),
        }
    }
}

/// A failed request as the bus reports it.
impl From<Failure> for BusError {
    fn from(f: Failure) -> BusError {
        match f {
            Failure::TimedOut {
                waiting_for,
                after_ms,
            } => BusError::TimedOut {
                waiting_for,
                after_ms,
            },
            Failure::ResetSuspected(evidence) => BusError::Reset(evidence),
            Failure::Device(m) => BusError::Device(DeviceFault::Refused(m)),
            Failure::Garbled(l) => BusError::Device(DeviceFault::Garbled(l)),
            Failure::Unexpected(m) => BusError::Device(DeviceFault::Unexpected(m)),
        }
    }
}

/// The outcome of feeding a line (or the clock).
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Waiting,
    /// The `SET`'s own `READY` arrived, `after_ms` after it was written.
    SetDone {
        after_ms: u64,
    },
    /// `GET` answered.
    Angles([f64; CHANNELS]),
    Failed(Failure),
}

/// One request in flight.
#[derive(Debug, Clone)]
pub struct Exchange {
    echo: String,
    is_set: bool,
    stage: Stage,
    sent_at_ms: u64,
    deadline_ms: u64,
    earliest_ready_ms: u64,
    motion_ms: u64,
    /// While syncing after the port opened, a boot banner before the echo is expected.
    banner_expected: bool,
    banners: u32,
    margin_ms: u64,
}

impl Exchange {
    /// A `SET` written at `sent_at_ms` (host clock) whose modelled motion is `motion_ms`
    /// (device clock).
    pub fn set(
        command: &SetCommand,
        sent_at_ms: u64,
        motion_ms: u64,
        timing: &TimingModel,
    ) -> Self {
        Exchange {
            echo: command.line(),
            is_set: true,
            stage: Stage::Echo,
            sent_at_ms,
            deadline_ms: sent_at_ms + timing.set_deadline_ms(motion_ms),
            earliest_ready_ms: timing.earliest_ready_ms(motion_ms),
            motion_ms: timing.host_ms(motion_ms),
            banner_expected: false,
            banners: 0,
            margin_ms: timing.margin_ms,
        }
    }

    /// A `GET` written at `sent_at_ms`.
    pub fn get(sent_at_ms: u64, timing: &TimingModel) -> Self {
        Exchange {
            echo: GET_LINE.to_string(),
            is_set: false,
            stage: Stage::Echo,
            sent_at_ms,
            deadline_ms: sent_at_ms + timing.reply_deadline_ms(),
            earliest_ready_ms: 0,
            motion_ms: 0,
            banner_expected: false,
            banners: 0,
            margin_ms: timing.margin_ms,
        }
    }

    /// A `GET` sent right after opening the port when no banner has come yet: the board may
    /// still be booting, so one `READY` before the echo is its banner, and the deadline runs
    /// from it (the `GET` may wait in the receive buffer, or be lost in the bootloader).
    pub fn get_at_boot(sent_at_ms: u64, timing: &TimingModel) -> Self {
        Exchange {
            banner_expected: true,
            ..Exchange::get(sent_at_ms, timing)
        }
    }

    /// How many boot banners this exchange accepted.
    pub fn banners(&self) -> u32 {
        self.banners
    }

    /// Host time after which the request has timed out, ms.
    pub fn deadline_ms(&self) -> u64 {
        self.deadline_ms
    }

    /// Call when the clock reaches `now_ms` with no line: a time-out past the deadline.
    pub fn check_deadline(&self, now_ms: u64) -> Step {
        if now_ms >= self.deadline_ms {
            Step::Failed(Failure::TimedOut {
                waiting_for: self.stage.describe(self.is_set),
                after_ms: now_ms.saturating_sub(self.sent_at_ms),
            })
        } else {
            Step::Waiting
        }
    }

    /// Feeds one reply line that arrived at `now_ms`.
    pub fn feed(&mut self, now_ms: u64, reply: &Reply) -> Step {
        let waited = now_ms.saturating_sub(self.sent_at_ms);
        match (self.stage, reply) {
            (_, Reply::Garbled(line)) => Step::Failed(Failure::Garbled(line.clone())),
            (Stage::Echo, Reply::Raw(line)) if *line == self.echo => {
                self.stage = if self.is_set {
                    Stage::Count
                } else {
                    Stage::Angles
                };
                Step::Waiting
            }
            (Stage::Echo, Reply::Raw(line)) => Step::Failed(Failure::Unexpected(format!(
                "the device echoed '{line}' for '{}'",
                self.echo
            ))),
            (Stage::Ready, Reply::Ready) if waited < self.earliest_ready_ms => {
                Step::Failed(Failure::ResetSuspected(ResetEvidence::EarlyReady {
                    line: self.echo.clone(),
                    after_ms: waited,
                    motion_ms: self.motion_ms,
                }))
            }
            (Stage::Ready, Reply::Ready) => Step::SetDone { after_ms: waited },
            (Stage::Echo, Reply::Ready) if self.banner_expected && self.banners == 0 => {
                self.banners = 1;
                self.deadline_ms = now_ms + self.margin_ms;
                Step::Waiting
            }
            (stage, Reply::Ready) => {
                Step::Failed(Failure::ResetSuspected(ResetEvidence::ReadyOutOfPlace {
                    waiting_for: stage.describe(self.is_set),
                }))
            }
            (Stage::Count, Reply::Count(6)) => {
                self.stage = Stage::Ready;
                Step::Waiting
            }
            (Stage::Count, Reply::Count(n)) => Step::Failed(Failure::Device(format!(
                "the firmware parsed COUNT={n} of '{}' (it needs 6 integers)",
                self.echo
            ))),
            (Stage::Angles, Reply::Angles(a)) => Step::Angles(*a),
            (_, Reply::ErrBadFormat) => Step::Failed(Failure::Device(format!(
                "ERR BAD_FORMAT for '{}'",
                self.echo
            ))),
            (_, Reply::ErrUnknownCmd) => Step::Failed(Failure::Device(format!(
                "ERR UNKNOWN_CMD for '{}'",
                self.echo
            ))),
            (stage, other) => Step::Failed(Failure::Unexpected(format!(
                "{other:?} while waiting for {}",
                stage.describe(self.is_set)
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::codec::{LineFramer, parse_line};

    fn timing() -> TimingModel {
        TimingModel {
            step_ms: 49,
            margin_ms: 1500,
            early_ready_ratio: 0.5,
            time_scale: 1.0,
        }
    }

    fn run(ex: &mut Exchange, stream: &[(u64, &[u8])]) -> Step {
        let mut framer = LineFramer::new(256);
        for (t, bytes) in stream {
            for line in framer.push(bytes) {
                let step = ex.feed(*t, &parse_line(&line));
                if step != Step::Waiting {
                    return step;
                }
            }
        }
        Step::Waiting
    }

    #[test]
    fn set_completes_on_its_own_ready_split_across_reads() {
        let cmd = SetCommand::new([10, 0, 0, 0, 0, 0]);
        let mut ex = Exchange::set(&cmd, 1000, 784, &timing());
        let step = run(
            &mut ex,
            &[
                (1001, b"RAW: 'SET 10 0"),
                (1002, b" 0 0 0 0'\r\nCOU"),
                (1003, b"NT=6\r"),
                (1784, b"\nREA"),
                (1785, b"DY\r\n"),
            ],
        );
        assert_eq!(step, Step::SetDone { after_ms: 785 });
        assert_eq!(ex.deadline_ms(), 1000 + 784 + 1500);
    }

    #[test]
    fn get_gives_angles() {
        let mut ex = Exchange::get(0, &timing());
        let step = run(
            &mut ex,
            &[(3, b"RAW: 'GET'\r\nANGLES 90.0 -90.0 0.0 0.0 0.0 0.0\r\n")],
        );
        assert_eq!(step, Step::Angles([90.0, -90.0, 0.0, 0.0, 0.0, 0.0]));
    }

    #[test]
    fn ready_right_after_count_is_a_reset_not_a_success() {
        let cmd = SetCommand::new([90, -90, 0, 0, 0, 0]);
        let mut ex = Exchange::set(&cmd, 0, 8624, &timing());
        let step = run(
            &mut ex,
            &[
                (2, b"RAW: 'SET 90 -90 0 0 0 0'\r\nCOUNT=6\r\n"),
                (1302, b"READY\r\n"),
            ],
        );
        assert!(
            matches!(
                &step,
                Step::Failed(Failure::ResetSuspected(ResetEvidence::EarlyReady {
                    after_ms: 1302,
                    ..
                }))
            ),
            "{step:?}"
        );
        assert!(
            format!(
                "{}",
                match step {
                    Step::Failed(f) => f,
                    other => panic!("{other:?}"),
                }
            )
            .contains("controller reset")
        );
    }

    #[test]
    fn ready_before_the_echo_or_count_is_a_reset() {
        let cmd = SetCommand::new([1, 0, 0, 0, 0, 0]);
        let mut ex = Exchange::set(&cmd, 0, 343, &timing());
        assert!(matches!(
            run(&mut ex, &[(5, b"READY\r\n")]),
            Step::Failed(Failure::ResetSuspected(_))
        ));
        let mut ex = Exchange::set(&cmd, 0, 343, &timing());
        assert!(matches!(
            run(&mut ex, &[(5, b"RAW: 'SET 1 0 0 0 0 0'\r\nREADY\r\n")]),
            Step::Failed(Failure::ResetSuspected(_))
        ));
        let mut ex = Exchange::get(0, &timing());
        assert!(matches!(
            run(&mut ex, &[(5, b"RAW: 'GET'\r\nREADY\r\n")]),
            Step::Failed(Failure::ResetSuspected(_))
        ));
    }

    #[test]
    fn a_get_at_boot_accepts_one_banner_before_its_echo() {
        let mut ex = Exchange::get_at_boot(0, &timing());
        assert_eq!(run(&mut ex, &[(1400, b"READY\r\n")]), Step::Waiting);
        assert_eq!(ex.banners(), 1);
        assert_eq!(ex.deadline_ms(), 1400 + 1500);
        let step = run(
            &mut ex,
            &[(1401, b"RAW: 'GET'\r\nANGLES 0.0 0.0 0.0 0.0 0.0 0.0\r\n")],
        );
        assert_eq!(step, Step::Angles([0.0; 6]));
        // A second banner is a reset again.
        let mut ex = Exchange::get_at_boot(0, &timing());
        let step = run(&mut ex, &[(10, b"READY\r\nREADY\r\n")]);
        assert!(
            matches!(step, Step::Failed(Failure::ResetSuspected(_))),
            "{step:?}"
        );
    }

    #[test]
    fn time_out_is_a_failure_at_the_deadline_only() {
        let cmd = SetCommand::new([1, 0, 0, 0, 0, 0]);
        let mut ex = Exchange::set(&cmd, 100, 343, &timing());
        assert_eq!(
            run(&mut ex, &[(101, b"RAW: 'SET 1 0 0 0 0 0'\r\nCOUNT=6\r\n")]),
            Step::Waiting
        );
        assert_eq!(ex.check_deadline(100 + 343 + 1499), Step::Waiting);
        let step = ex.check_deadline(100 + 343 + 1500);
        assert_eq!(
            step,
            Step::Failed(Failure::TimedOut {
                waiting_for: "READY at the end of the move",
                after_ms: 1843
            })
        );
        if let Step::Failed(f) = step {
            assert!(f.to_string().contains("timed out"));
        }
    }

    #[test]
    fn device_errors_garble_and_stray_lines_fail() {
        let cmd = SetCommand::new([1, 0, 0, 0, 0, 0]);
        let mut ex = Exchange::set(&cmd, 0, 343, &timing());
        assert!(matches!(
            run(
                &mut ex,
                &[(
                    1,
                    b"RAW: 'SET 1 0 0 0 0 0'\r\nCOUNT=5\r\nERR BAD_FORMAT\r\n"
                )]
            ),
            Step::Failed(Failure::Device(_))
        ));
        let mut ex = Exchange::set(&cmd, 0, 343, &timing());
        assert!(matches!(
            run(&mut ex, &[(1, b"RAW: 'SET 9 0 0 0 0 0'\r\n")]),
            Step::Failed(Failure::Unexpected(_))
        ));
        let mut ex = Exchange::get(0, &timing());
        assert!(matches!(
            run(&mut ex, &[(1, b"RAW: \xffGET'\r\n")]),
            Step::Failed(Failure::Garbled(_))
        ));
        let mut ex = Exchange::get(0, &timing());
        assert!(matches!(
            run(&mut ex, &[(1, b"RAW: 'GET'\r\nERR UNKNOWN_CMD\r\n")]),
            Step::Failed(Failure::Device(_))
        ));
        let mut ex = Exchange::get(0, &timing());
        assert!(matches!(
            run(&mut ex, &[(1, b"RAW: 'GET'\r\nCOUNT=6\r\n")]),
            Step::Failed(Failure::Unexpected(_))
        ));
    }
}
