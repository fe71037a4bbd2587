//! Every terminating signal (SIGQUIT, SIGUSR1, SIGALRM, SIGABRT sent from outside, as well as
//! SIGHUP, SIGINT and SIGTERM)
//! stops the arm, gives the terminal back (cooked, main screen, cursor shown) and ends the
//! console with 128 + the signal's number, the log naming the signal and where the arm stopped.

use crate::console_e2e::{Pane, assert_restored, is_ready};
use std::process::Command;

fn pid_of(pane: &Pane) -> String {
    let log = pane.log();
    log.split("started, pid ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .expect("the console logs its pid")
        .to_string()
}

fn ends_on(signal: &str, status: i32) {
    let pane = Pane::start("");
    pane.wait_for("the bus to connect", is_ready);
    let kill = Command::new("kill")
        .args([&format!("-{signal}"), &pid_of(&pane)])
        .output()
        .unwrap();
    assert!(kill.status.success());
    let s = pane.wait_for("the console to exit", |s| {
        s.contains("[exited") && s.contains("[stty done]")
    });
    assert!(s.contains(&format!("[exited {status}]")), "{signal}:\n{s}");
    assert_restored(&pane, &s);
    let cursor = pane.tmux(&["display-message", "-p", "-t", "e2e", "#{cursor_flag}"]);
    assert_eq!(
        String::from_utf8_lossy(&cursor.stdout).trim(),
        "1",
        "{signal}: the cursor is still hidden"
    );
    let log = pane.log();
    assert!(
        log.contains(&format!(
            "SIG{signal}: stopping at the next segment boundary and quitting"
        )),
        "{log}"
    );
    assert!(log.contains("terminal restored"), "{log}");
    // Where the arm stopped: the pose it connected at (nothing moved).
    assert!(
        log.lines()
            .last()
            .is_some_and(|l| l.ends_with("the arm stopped at servo angles 0,0,0,0,0,0 deg")),
        "{log}"
    );
}

#[test]
fn sigquit_restores_the_terminal_and_exits_131() {
    ends_on("QUIT", 131);
}

#[test]
fn sigusr1_restores_the_terminal_and_exits_138() {
    ends_on("USR1", 138);
}

#[test]
fn sigalrm_restores_the_terminal_and_exits_142() {
    ends_on("ALRM", 142);
}

#[test]
fn sigterm_exits_143() {
    ends_on("TERM", 143);
}

#[test]
fn sigint_exits_130() {
    ends_on("INT", 130);
}

/// Quitting waits for the bus thread, which cannot cut short the Uno's boot wait (at time
/// scale 10 about 28 s): a second signal does not wait, it restores the terminal and exits.
#[test]
fn a_second_signal_ends_a_console_stuck_in_its_quit_at_once() {
    let pane = Pane::start_at("10", "");
    pane.wait_for("the console to start connecting", |s| {
        s.contains("connecting")
    });
    let pid = pid_of(&pane);
    let term = |signal: &str| {
        Command::new("kill")
            .args([signal, pid.as_str()])
            .output()
            .unwrap()
            .status
            .success()
    };
    assert!(term("-TERM"));
    // The first one was taken: the loop has logged it (and now waits for the bus).
    let deadline = std::time::Instant::now() + crate::support::PATIENCE;
    while !pane.log().contains("SIGTERM: stopping") {
        assert!(std::time::Instant::now() < deadline, "{}", pane.log());
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let asked = std::time::Instant::now();
    // Should quitting no longer wait for the connect, the console may be gone already.
    let _ = term("-TERM");
    let s = pane.wait_for("the console to exit", |s| {
        s.contains("[exited") && s.contains("[stty done]")
    });
    assert!(
        asked.elapsed() < std::time::Duration::from_secs(10),
        "{:?}",
        asked.elapsed()
    );
    assert!(s.contains("[exited 143]"), "{s}");
    assert_restored(&pane, &s);
}

/// Sent from outside, the signals whose default action dumps core are requests to end, too.
#[test]
fn sigabrt_from_outside_restores_the_terminal_and_exits_134() {
    ends_on("ABRT", 134);
}

#[test]
fn sigtrap_from_outside_restores_the_terminal_and_exits_133() {
    ends_on("TRAP", 133);
}

#[test]
fn sigsys_from_outside_restores_the_terminal_and_exits_159() {
    ends_on("SYS", 159);
}
