//! The signals that end the console, what each is called, and the one the console ended on:
//! after it, the process exits with 128 + its number, as a shell reports a process killed by
//! it (130 SIGINT, 129 SIGHUP, 143 SIGTERM), so that scripts can tell.
//!
//! The signal is kept in a process-wide cell because a signal is process-wide: the console
//! records it, `main` reads it when the console has given the terminal back.

use super::event::Signal;
use signal_hook::consts::signal::{
    SIGALRM, SIGHUP, SIGINT, SIGIO, SIGPROF, SIGQUIT, SIGTERM, SIGUSR1, SIGUSR2, SIGVTALRM,
    SIGXCPU, SIGXFSZ,
};
use std::sync::atomic::{AtomicI32, Ordering};

/// Every signal whose default action ends the process and that a handler may catch (not
/// SIGKILL or SIGSTOP; not SIGSEGV, SIGBUS, SIGILL and SIGFPE, which only a fault of the
/// process raises and which no safe handler can return from). Each is turned into a soft stop
/// and a clean exit with the terminal restored. SIGABRT, SIGTRAP and SIGSYS are among them:
/// sent from outside (`kill -ABRT`) they are an operator's or a supervisor's request like any
/// other; raised by the process itself (an abort) the default action still follows the
/// handler, as before.
pub const TERMINATING: [i32; 17] = [
    SIGHUP,
    SIGINT,
    SIGQUIT,
    SIGTERM,
    SIGUSR1,
    SIGUSR2,
    SIGALRM,
    SIGVTALRM,
    SIGPROF,
    SIGXCPU,
    SIGXFSZ,
    SIGIO,
    nix::libc::SIGPWR,
    nix::libc::SIGSTKFLT,
    nix::libc::SIGABRT,
    nix::libc::SIGTRAP,
    nix::libc::SIGSYS,
];

static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// Notes that `signal` arrived; true when it is the first.
pub fn record(signal: i32) -> bool {
    RECEIVED
        .compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst)
        .is_ok()
}

/// The first signal the console received, if any.
pub fn received() -> Option<i32> {
    Some(RECEIVED.load(Ordering::SeqCst)).filter(|s| *s != 0)
}

/// 128 + the signal's number, the exit status of a process the signal ended.
pub fn exit_status(signal: i32) -> u8 {
    u8::try_from(128 + signal).unwrap_or(u8::MAX)
}

impl Signal {
    pub fn from_number(number: i32) -> Signal {
        match number {
            SIGHUP => Signal::HangUp,
            SIGTERM => Signal::Terminate,
            SIGINT => Signal::Interrupt,
            other => Signal::Other(other),
        }
    }

    pub fn number(self) -> i32 {
        match self {
            Signal::HangUp => SIGHUP,
            Signal::Terminate => SIGTERM,
            Signal::Interrupt => SIGINT,
            Signal::Other(n) => n,
        }
    }

    /// As the log says it: `SIGHUP (the terminal went away)`, `SIGQUIT`.
    pub fn describe(self) -> String {
        match self {
            Signal::HangUp => "SIGHUP (the terminal went away)".to_string(),
            other => signal_hook::low_level::signal_name(other.number())
                .map_or_else(|| format!("signal {}", other.number()), str::to_string),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_are_named_and_numbered_as_a_shell_reports_them() {
        assert_eq!(exit_status(SIGINT), 130);
        assert_eq!(exit_status(SIGHUP), 129);
        assert_eq!(exit_status(SIGTERM), 143);
        assert_eq!(Signal::from_number(SIGQUIT).describe(), "SIGQUIT");
        assert_eq!(Signal::from_number(SIGUSR1).describe(), "SIGUSR1");
        assert_eq!(Signal::from_number(SIGTERM), Signal::Terminate);
        for s in TERMINATING {
            assert_eq!(Signal::from_number(s).number(), s);
            assert!(!signal_hook::consts::FORBIDDEN.contains(&s), "{s}");
        }
    }
}
