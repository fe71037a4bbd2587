//! The real binary as an operator uses it, inside tmux at 80x24: jog a joint and watch the
//! simulated arm move, tune an offset, save it (the config then differs only in that value,
//! comments kept), quit with the terminal restored; and the same restore after SIGHUP.
//!
//! Every wait has a deadline ([`PATIENCE`]) and polls the screen; nothing sleeps a fixed time.

use crate::support::{BIN, CONFIG, Device, PATIENCE};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const POLL: Duration = Duration::from_millis(50);

/// The simulated world's speed here, wall s per simulated s: 10x. At 20x a machine loaded by
/// other suites starved the live simulator long enough for the driver's reply margin (about
/// 80 ms of wall time at 20x) to pass at connect.
const E2E_TIME_SCALE: &str = "0.1";

/// A private tmux server (its own socket) running the console in one 80x24 pane; killed on
/// drop. After the console exits the pane prints its exit status and `stty -a`.
pub(crate) struct Pane {
    socket: String,
    pub(crate) dir: tempfile::TempDir,
}

impl Pane {
    pub(crate) fn start(extra: &str) -> Pane {
        Pane::start_at(E2E_TIME_SCALE, extra)
    }

    /// The console at this `--time-scale`.
    pub(crate) fn start_at(time_scale: &str, extra: &str) -> Pane {
        Pane::start_with(time_scale, extra, false)
    }

    /// With live detections on (the Live tab's test): they cost a vision pass a frame.
    pub(crate) fn start_live(extra: &str) -> Pane {
        Pane::start_with(E2E_TIME_SCALE, extra, true)
    }

    /// With the simulated camera and live detections on (the tuning gauge's test), at this
    /// `--time-scale`.
    pub(crate) fn start_with_camera(time_scale: &str, extra: &str) -> Pane {
        Pane::start_config(time_scale, extra, true, true)
    }

    fn start_with(time_scale: &str, extra: &str, live: bool) -> Pane {
        Pane::start_config(time_scale, extra, live, false)
    }

    /// With the simulated camera, live detections off and these config texts replaced.
    pub(crate) fn start_replacing(time_scale: &str, extra: &str, replace: &[(&str, &str)]) -> Pane {
        Pane::start_edited(time_scale, extra, false, true, replace)
    }

    fn start_config(time_scale: &str, extra: &str, live: bool, camera: bool) -> Pane {
        Pane::start_edited(time_scale, extra, live, camera, &[])
    }

    fn start_edited(
        time_scale: &str,
        extra: &str,
        live: bool,
        camera: bool,
        replace: &[(&str, &str)],
    ) -> Pane {
        let dir = tempfile::tempdir().unwrap();
        let config = dir.path().join("visarm.toml");
        // The camera is off: nothing here looks at frames, and it saves the machine's CPU
        // (the live simulator at 20x must keep up on a loaded machine).
        let mut text = std::fs::read_to_string(CONFIG).unwrap();
        if !camera {
            text = text.replace("camera_fps = 2 ", "camera_fps = 0 ");
        }
        if !live {
            text = text.replace("live_detect_hz = 2 ", "live_detect_hz = 0 ");
        }
        for (from, to) in replace {
            assert!(text.contains(from), "{from}");
            text = text.replace(from, to);
        }
        std::fs::write(&config, text).unwrap();
        let socket = format!("visarm-e2e-{}", std::process::id());
        let log = dir.path().join("console.log");
        // In the temporary directory: recordings go under ./recordings.
        let script = format!(
            "cd {} && {BIN} --config {} --log-file {} --time-scale {time_scale} {extra}; \
             echo \"[exited $?]\"; stty -a; echo \"[stty done]\"; sleep 600",
            dir.path().display(),
            config.display(),
            log.display()
        );
        let pane = Pane { socket, dir };
        pane.tmux(&[
            "-f",
            "/dev/null",
            "new-session",
            "-d",
            "-s",
            "e2e",
            "-x",
            "80",
            "-y",
            "24",
            &script,
        ]);
        pane
    }

    pub(crate) fn tmux(&self, args: &[&str]) -> Output {
        let out = Command::new("tmux")
            .arg("-L")
            .arg(&self.socket)
            .args(args)
            .output()
            .expect("run tmux");
        assert!(
            out.status.success(),
            "tmux {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    }

    pub(crate) fn config(&self) -> PathBuf {
        self.dir.path().join("visarm.toml")
    }

    pub(crate) fn log(&self) -> String {
        std::fs::read_to_string(self.dir.path().join("console.log")).unwrap_or_default()
    }

    pub(crate) fn keys(&self, keys: &[&str]) {
        let mut args = vec!["send-keys", "-t", "e2e"];
        args.extend_from_slice(keys);
        self.tmux(&args);
    }

    pub(crate) fn screen(&self) -> String {
        String::from_utf8_lossy(&self.tmux(&["capture-pane", "-p", "-t", "e2e"]).stdout)
            .into_owned()
    }

    /// Polls the screen until `done` holds, or fails with the last screen and the log.
    pub(crate) fn wait_for(&self, what: &str, mut done: impl FnMut(&str) -> bool) -> String {
        let deadline = Instant::now() + PATIENCE;
        loop {
            let s = self.screen();
            if done(&s) {
                return s;
            }
            assert!(
                Instant::now() < deadline,
                "waited {PATIENCE:?} for {what}; screen:\n{s}\nlog:\n{}",
                self.log()
            );
            std::thread::sleep(POLL);
        }
    }

    /// As `wait_for`, for a screen that should stand still (a dialog): the
    /// same capture twice in a row, so a frame tmux caught half drawn is
    /// never the one checked.
    pub(crate) fn wait_for_settled(&self, what: &str, done: impl Fn(&str) -> bool) -> String {
        let mut last = String::new();
        self.wait_for(what, |s| {
            let settled = done(s) && s == last;
            last = s.to_string();
            settled
        })
    }

    fn alternate_screen_on(&self) -> bool {
        let out = self.tmux(&["display-message", "-p", "-t", "e2e", "#{alternate_on}"]);
        String::from_utf8_lossy(&out.stdout).trim() == "1"
    }
}

impl Drop for Pane {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["-L", &self.socket, "kill-server"])
            .output();
    }
}

/// The joint's row of the joints panel: (angle, servo column).
fn joint_row(screen: &str, joint: &str) -> Option<(String, String)> {
    let line = screen.lines().find(|l| {
        l.trim_start_matches(['│', ' ', '▶'])
            .starts_with(&format!("{joint} "))
    })?;
    let fields: Vec<&str> = line
        .trim_matches('│')
        .split_whitespace()
        .filter(|f| *f != "▶")
        .collect();
    // joint angle offset servo min gauge max
    Some((fields.get(1)?.to_string(), fields.get(3)?.to_string()))
}

/// The true tool point the joints panel shows on the simulator, mm.
fn true_tool(screen: &str) -> Option<[f64; 3]> {
    let line = screen.lines().find(|l| l.contains(" true "))?;
    let rest = line.split(" true ").nth(1)?;
    let v: Vec<f64> = rest
        .split_whitespace()
        .take(3)
        .filter_map(|t| t.parse().ok())
        .collect();
    Some([*v.first()?, *v.get(1)?, *v.get(2)?])
}

/// The status line: two above the key hints (the sort engine's line is between).
pub(crate) fn status_line(screen: &str) -> String {
    let lines: Vec<&str> = screen.lines().collect();
    lines
        .iter()
        .position(|l| l.starts_with("?:help"))
        .and_then(|i| i.checked_sub(2))
        .and_then(|i| lines.get(i))
        .map_or_else(String::new, |l| l.to_string())
}

pub(crate) fn is_ready(screen: &str) -> bool {
    status_line(screen).contains("│ ready │")
}

/// After the console exited: the shell's `stty -a` shows a cooked terminal again.
pub(crate) fn assert_restored(pane: &Pane, screen: &str) {
    assert!(
        !pane.alternate_screen_on(),
        "still on the alternate screen:\n{screen}"
    );
    let stty: String = screen
        .lines()
        .skip_while(|l| !l.starts_with("[exited"))
        .take_while(|l| !l.starts_with("[stty done]"))
        .collect::<Vec<_>>()
        .join(" ");
    for flag in ["icanon", "echo", "icrnl", "opost"] {
        assert!(
            stty.split_whitespace().any(|w| w == flag),
            "terminal not restored ({flag} off):\n{screen}"
        );
    }
}

#[test]
fn jog_tune_save_and_quit_on_the_simulator() {
    let pane = Pane::start("");
    let before = std::fs::read_to_string(pane.config()).unwrap();
    pane.wait_for("the bus to connect", is_ready);

    // Survey first: there the base turns the tool sideways, which the truth shows.
    pane.keys(&["S"]);
    let s = pane.wait_for("the survey pose", |s| {
        is_ready(s) && joint_row(s, "base") == Some(("-6.0".into(), "-6".into()))
    });
    let at_survey = true_tool(&s).expect("the true tool point");

    // Five presses, five 1-degree steps of the base.
    pane.keys(&["l", "l", "l", "l", "l"]);
    pane.wait_for("the base jog", |s| {
        is_ready(s) && joint_row(s, "base") == Some(("-1.0".into(), "-1".into()))
    });
    // The simulated arm really turned: its tool point moved sideways (about 12 mm at this
    // reach), as the firmware's servo angles drove its physics.
    pane.wait_for("the simulated arm to follow", |s| {
        true_tool(s).is_some_and(|t| (t[1] - at_survey[1]).abs() > 5.0)
    });

    // Tune the base offset by +2: same joint angle, servo angle +2.
    pane.keys(&["o", "]", "l", "l"]);
    pane.wait_for("the tuned offset", |s| {
        is_ready(s)
            && s.contains("+2.00*")
            && joint_row(s, "base") == Some(("-1.0".into(), "+1".into()))
            && status_line(s).contains("visarm.toml*")
    });

    // Save: the diff first, then y.
    pane.keys(&["C-s"]);
    let s = pane.wait_for_settled("the save diff", |s| s.contains("Save offsets?"));
    assert!(s.contains("+ offset_deg = 2.00"), "{s}");
    pane.keys(&["y"]);
    pane.wait_for("the save", |s| !status_line(s).contains("visarm.toml*"));

    let after = std::fs::read_to_string(pane.config()).unwrap();
    let changed: Vec<(usize, &str, &str)> = before
        .lines()
        .zip(after.lines())
        .enumerate()
        .filter(|(_, (a, b))| a != b)
        .map(|(i, (a, b))| (i + 1, a, b))
        .collect();
    assert_eq!(before.lines().count(), after.lines().count());
    assert_eq!(
        changed,
        vec![(
            17,
            "offset_deg = 0.0    # servo minus joint angle, deg",
            "offset_deg = 2.00    # servo minus joint angle, deg"
        )],
        "only [joints.base].offset_deg changes, its comment kept"
    );
    let backup = std::fs::read_to_string(pane.dir.path().join("visarm.toml.bak")).unwrap();
    assert_eq!(backup, before, "the previous file is kept as .bak");

    // Nothing unsaved and nothing moving: q quits at once, the terminal comes back.
    pane.keys(&["q"]);
    let s = pane.wait_for("the console to exit", |s| {
        s.contains("[exited 0]") && s.contains("[stty done]")
    });
    assert_restored(&pane, &s);
    let log = pane.log();
    assert!(log.contains("saved 1 offset(s)"), "{log}");
    // Every line of the file carries its date and time: `2026-12-17T15:42:57.123Z ...`.
    for line in log.lines() {
        let stamp = line.split(' ').next().unwrap_or_default();
        let b = stamp.as_bytes();
        assert!(
            b.len() == 24 && b[4] == b'-' && b[7] == b'-' && b[10] == b'T' && b[23] == b'Z',
            "{line}"
        );
    }
}

#[test]
fn sighup_stops_and_restores_the_terminal() {
    let pane = Pane::start("");
    pane.wait_for("the bus to connect", is_ready);
    pane.keys(&["S"]);
    pane.wait_for("the move to start", |s| status_line(s).contains("moving"));
    let log = pane.log();
    let pid = log
        .split("started, pid ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .expect("the console logs its pid");
    let kill = Command::new("kill").args(["-HUP", pid]).output().unwrap();
    assert!(kill.status.success());
    let s = pane.wait_for("the console to exit", |s| {
        s.contains("[exited") && s.contains("[stty done]")
    });
    assert!(s.contains("[exited 129]"), "128 + SIGHUP:\n{s}");
    assert_restored(&pane, &s);
    let log = pane.log();
    assert!(
        log.contains("SIGHUP (the terminal went away): stopping at the next segment boundary"),
        "{log}"
    );
    // The log says where the arm stopped: the move's last segment, the file's last line.
    let last = log.lines().last().unwrap_or_default();
    let at = last
        .split("terminal restored; the arm stopped at servo angles ")
        .nth(1)
        .and_then(|r| r.strip_suffix(" deg"))
        .unwrap_or_else(|| panic!("the last line says where the arm stopped: {log}"));
    let servo: Vec<&str> = at.split(',').collect();
    assert_eq!(servo.len(), 6, "{last}");
    let ended = log
        .lines()
        .filter_map(|l| {
            l.split(" stopped between segments; the arm stands at servo ")
                .nth(1)
                .or_else(|| l.contains("move #1 done").then_some(""))
        })
        .next_back()
        .unwrap_or_else(|| panic!("the move's end is logged: {log}"));
    if !ended.is_empty() {
        assert_eq!(ended.split(' ').collect::<Vec<_>>(), servo, "{log}");
    }
}

#[test]
fn a_real_arm_is_connected_only_after_the_operator_says_yes() {
    // The simulated firmware on a pseudo-terminal stands in for the Uno.
    let device = Device::spawn(E2E_TIME_SCALE.parse().unwrap(), &[]);
    let pane = Pane::start(&format!("--port {}", device.path));
    // tmux may capture a frame half drawn: wait for the whole of it (the
    // question and the status line below it), then check what it says.
    let s = pane.wait_for("the question", |s| {
        s.contains("Connect the arm?") && !status_line(s).is_empty()
    });
    assert!(s.contains("every servo jumps to 0 deg"), "{s}");
    // The connect key answers its own question, and the question says so.
    assert!(s.contains("y or C: yes"), "{s}");
    assert!(status_line(&s).contains("not connected"), "{s}");
    assert!(device.received().is_empty(), "nothing before the answer");
    pane.keys(&["y"]);
    pane.wait_for("the connection", |s| status_line(s).contains("│ ready │"));
    pane.keys(&["l"]);
    pane.wait_for("the jog", |s| {
        joint_row(s, "base") == Some(("+1.0".into(), "+1".into()))
    });
    // Connecting reads the angles and sends nothing else until the jog's SET: nothing moves.
    device.assert_received_before(&["GET", "HELLO"], "SET");
    let sets: Vec<String> = device
        .received()
        .into_iter()
        .filter(|l| l.starts_with("SET"))
        .collect();
    assert_eq!(sets, ["SET 1 0 0 0 0 0"], "one press, one gated SET");
    pane.keys(&["q"]);
    let s = pane.wait_for("the console to exit", |s| {
        s.contains("[exited 0]") && s.contains("[stty done]")
    });
    assert_restored(&pane, &s);
}

/// The line of the status area that shows the sort engine.
fn engine_line(screen: &str) -> String {
    screen
        .lines()
        .find(|l| l.starts_with("sort: "))
        .map_or_else(String::new, str::to_string)
}

#[test]
fn a_folder_camera_gives_a_real_arm_the_sort_engine() {
    // A still survey frame as the camera, the simulated firmware on a pty as the Uno.
    let frames = crate::support::survey_frame_dir(7, 3);
    let device = Device::spawn(E2E_TIME_SCALE.parse().unwrap(), &[]);
    let pane = Pane::start(&format!(
        "--port {} --camera {}",
        device.path,
        frames.path().display()
    ));
    pane.wait_for("the question", |s| s.contains("Connect the arm?"));
    pane.keys(&["y"]);
    pane.wait_for("the connection", is_ready);
    let s = pane.wait_for("the engine", |s| engine_line(s).contains("paused"));
    assert!(
        engine_line(&s).contains("go to the survey pose"),
        "the first step is shown before it is taken: {s}"
    );
    // Survey move, settle, look: three steps, each waited for.
    pane.keys(&["n"]);
    pane.wait_for("the survey move", |s| engine_line(s).contains("→ wait"));
    pane.keys(&["n"]);
    pane.wait_for("the settle", |s| {
        engine_line(s).contains("look at the board")
    });
    pane.keys(&["n"]);
    pane.wait_for("the first pick", |s| engine_line(s).contains("move above"));
    let log = pane.log();
    assert!(log.contains("survey: 3 cube(s) seen"), "{log}");
    assert!(
        device
            .received()
            .iter()
            .any(|l| l == "SET -6 29 77 90 -10 0"),
        "the survey pose went to the arm: {:?}",
        device.received()
    );
    // Between steps nothing moves and nothing is unsaved: q quits at once.
    pane.keys(&["q"]);
    let s = pane.wait_for("the console to exit", |s| {
        s.contains("[exited 0]") && s.contains("[stty done]")
    });
    assert_restored(&pane, &s);
}

#[test]
fn a_recorded_console_session_replays() {
    let frames = crate::support::survey_frame_dir(7, 3);
    let pane = Pane::start(&format!("--camera {}", frames.path().display()));
    pane.wait_for("the bus to connect", is_ready);
    pane.keys(&["v"]);
    pane.wait_for("the recording", |s| status_line(s).contains("REC"));
    pane.keys(&["n"]);
    pane.wait_for("the survey move", |s| engine_line(s).contains("→ wait"));
    pane.keys(&["n"]);
    pane.wait_for("the settle", |s| {
        engine_line(s).contains("look at the board")
    });
    pane.keys(&["n"]);
    pane.wait_for("the first pick", |s| engine_line(s).contains("move above"));
    pane.keys(&["v"]);
    pane.wait_for("the recording to stop", |s| !status_line(s).contains("REC"));
    let log = pane.log();
    let dir = log
        .split("recording stopped: ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .unwrap_or_else(|| panic!("no recording directory in the log:\n{log}"));
    let session = pane.dir.path().join(dir);
    let events = std::fs::read_to_string(session.join("events.jsonl")).unwrap();
    let actions: Vec<serde_json::Value> = events
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(actions.len(), 3, "{events}");
    assert_eq!(actions[0]["outcome"], "moved");
    assert!(
        actions[2]["outcome"]
            .as_str()
            .unwrap()
            .starts_with("3 cube(s)"),
        "{events}"
    );
    let transcript = std::fs::read_to_string(session.join("transcript.jsonl")).unwrap();
    assert!(transcript.contains("SET -6 29 77 90 -10 0"), "{transcript}");
    let replay = Command::new(BIN)
        .args(["replay", "--headless", "--json"])
        .arg(&session)
        .output()
        .unwrap();
    assert!(replay.status.success(), "{replay:?}");
    let r: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert_eq!(r["frames"], 1, "{r}");
    assert_eq!(r["frames_matching"], 1, "{r}");
}

#[test]
fn the_register_key_registers_the_empty_board_at_the_survey_pose() {
    let frames = crate::support::survey_frame_dir(7, 0);
    let pane = Pane::start(&format!("--camera {}", frames.path().display()));
    pane.wait_for("the bus to connect", is_ready);
    pane.keys(&["R"]);
    pane.wait_for("the refusal", |_| pane.log().contains("press S first"));
    pane.keys(&["S"]);
    // The commanded angles change at the key press; the arm stands there once the move is done.
    pane.wait_for("the survey pose", |s| {
        is_ready(s) && pane.log().contains("move #1 done")
    });
    pane.keys(&["R"]);
    pane.wait_for("the registration", |_| {
        pane.log().contains("board registered")
    });
    let log = pane.log();
    assert!(
        log.contains("board registered (checkerboard): 45 corners"),
        "{log}"
    );
}

#[test]
fn space_during_a_run_stops_every_byte_until_release() {
    // The simulated firmware on a pty as the Uno, a still survey frame as the camera.
    let frames = crate::support::survey_frame_dir(7, 3);
    let device = Device::spawn(E2E_TIME_SCALE.parse().unwrap(), &[]);
    let pane = Pane::start(&format!(
        "--port {} --camera {}",
        device.path,
        frames.path().display()
    ));
    pane.wait_for("the question", |s| s.contains("Connect the arm?"));
    pane.keys(&["y"]);
    pane.wait_for("the connection", is_ready);
    pane.wait_for("the engine", |s| engine_line(s).contains("paused"));
    // Run, and stop once the run has looked and is picking (the survey move, the settle and
    // the look are behind it).
    pane.keys(&["r"]);
    pane.wait_for("the first pick", |_| {
        pane.log().contains("survey: 3 cube(s) seen")
    });
    pane.keys(&["Space"]);
    pane.wait_for("the latch", |s| {
        pane.log().contains("soft stop") && status_line(s).contains("STOP")
    });
    // The segment in flight may finish; then the device hears nothing more.
    pane.wait_for("the arm to rest", |s| !status_line(s).contains("moving"));
    let at_rest = quiet(&device);
    // A step, a run and a jog while latched: each is held at the bus, nothing sent.
    pane.keys(&["n"]);
    pane.wait_for("the held step", |_| {
        pane.log().contains("held: the soft stop is latched")
    });
    pane.keys(&["r", "l"]);
    let window = Instant::now() + Duration::from_secs(3);
    while Instant::now() < window {
        assert_eq!(
            device.received(),
            at_rest,
            "bytes reached the device while latched"
        );
        std::thread::sleep(POLL);
    }
    // Released: the run goes on only on n; its next step sends the held move.
    pane.keys(&["Space"]);
    pane.wait_for("the release", |_| pane.log().contains("soft stop released"));
    assert_eq!(
        device.received(),
        at_rest,
        "the release alone sends nothing"
    );
    pane.keys(&["n"]);
    device.wait_log("the resent move", |log| {
        log.iter().filter(|l| l.starts_with("rx: ")).count() > at_rest.len()
    });
    pane.keys(&["Space"]);
    pane.wait_for("the second latch", |_| {
        pane.log()
            .split("soft stop released")
            .nth(1)
            .is_some_and(|after| after.contains("soft stop"))
    });
    // The log is written before the screen is drawn: wait on the log for the move's end.
    pane.wait_for("the arm to rest", |_| {
        pane.log()
            .split("soft stop released")
            .nth(1)
            .is_some_and(|after| {
                after.contains("stopped between segments") || after.contains(" done")
            })
    });
    pane.keys(&["q"]);
    let s = pane.wait_for("the console to exit", |s| {
        s.contains("[exited 0]") && s.contains("[stty done]")
    });
    assert_restored(&pane, &s);
}

/// What the device received, once its log has been still for a moment (its reader thread
/// may lag behind the device by a few lines).
fn quiet(device: &Device) -> Vec<String> {
    let mut last = device.received();
    let mut still_since = Instant::now();
    while still_since.elapsed() < Duration::from_millis(300) {
        std::thread::sleep(POLL);
        let now = device.received();
        if now != last {
            last = now;
            still_since = Instant::now();
        }
    }
    last
}

#[test]
fn the_live_tab_lists_what_the_camera_sees_while_the_arm_stands() {
    let frames = crate::support::survey_frame_dir(7, 3);
    let pane = Pane::start_live(&format!("--camera {}", frames.path().display()));
    pane.wait_for("the bus to connect", is_ready);
    pane.keys(&["S"]);
    pane.wait_for("the survey pose", |_| pane.log().contains("move #1 done"));
    // Log → IK → Map → Detections → Live.
    pane.keys(&["Tab", "Tab", "Tab", "Tab"]);
    let s = pane.wait_for("the live detections", |s| {
        s.contains("Live · 3 cube(s)") && s.contains("(this frame)")
    });
    assert!(s.contains("robot mm"), "{s}");
}
