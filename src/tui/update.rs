//! `update(state, event) -> effects`: every decision of the console, without I/O. The loop
//! performs the effects and feeds what comes of them back in as events.

use super::action::{Axis, KeyAction, SortKey, axis_name};
use super::event::{Effect, Event};
use super::log::Level;
use super::state::{App, BackendKind, IkView, LinkStatus, Mode, Prompt, of, of_mut};
use crate::joint::Joint;
use crate::kinematics::IkSolution;
use crate::servo::{BusCommand, BusError, BusEvent, FirmwareId, ServoDeg};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind};
use std::collections::BTreeMap;

/// Offsets beyond this are refused by the config validation (`joints.*.offset_deg`), deg.
const OFFSET_LIMIT_DEG: f64 = 45.0;
/// Log entries one scroll key moves.
const LOG_PAGE: isize = 5;

pub fn update(app: &mut App, event: Event) -> Vec<Effect> {
    match event {
        Event::Key(key) => on_key(app, &key),
        Event::Bus(e) => {
            on_bus(app, e);
            Vec::new()
        }
        Event::Resize => Vec::new(),
        Event::Truth(t) => {
            app.truth = Some(t);
            Vec::new()
        }
        Event::CameraRate(r) => {
            app.camera_fps = r;
            Vec::new()
        }
        Event::Signal(s) => interrupt(app, &s.describe()),
        Event::SaveDiff { offsets, diff } => {
            match diff {
                Ok(diff) => app.prompt = Some(Prompt::Save { offsets, diff }),
                Err(e) => app.log(Level::Error, format!("cannot save the offsets: {e}")),
            }
            Vec::new()
        }
        Event::Saved { offsets, result } => {
            match result {
                Ok(backup) => {
                    for (joint, deg) in &offsets {
                        if let Some(saved) = of_mut(&mut app.saved_offsets_deg, *joint) {
                            *saved = *deg;
                        }
                    }
                    app.log(
                        Level::Info,
                        format!(
                            "saved {} offset(s) to {} (previous file kept as {backup})",
                            offsets.len(),
                            app.config_path.display()
                        ),
                    );
                }
                Err(e) => app.log(Level::Error, format!("save failed, nothing written: {e}")),
            }
            Vec::new()
        }
        Event::ConnectFailed(e) => {
            app.link = LinkStatus::NotConnected;
            app.log(Level::Error, format!("cannot connect: {e}"));
            Vec::new()
        }
        Event::Live(live) => {
            match live {
                Ok(view) => app.live = Some(view),
                Err(e) => {
                    // Said once per kind of failure, not at every frame.
                    if app.live_error.as_deref() != Some(e.as_str()) {
                        app.log(Level::Warn, format!("live detections: {e}"));
                        app.live_error = Some(e);
                    }
                }
            }
            Vec::new()
        }
        Event::Gauge(shown) => {
            app.gauge = Some(shown);
            Vec::new()
        }
        Event::Calibration(view) => {
            app.calibration = Some(view);
            Vec::new()
        }
        Event::Calibrated(done) => super::calibrate::finished(app, *done),
        Event::CalibrationDiff(diff) => {
            match diff {
                Ok(diff) => app.prompt = Some(Prompt::SaveCalibration { diff }),
                Err(e) => {
                    app.calibrated = None;
                    app.log(Level::Error, format!("cannot write the calibration: {e}"));
                }
            }
            Vec::new()
        }
        Event::CalibrationSaved(result) => super::calibrate::saved(app, result),
        Event::Log(lines) => {
            for (level, text) in lines {
                app.log(level, text);
            }
            Vec::new()
        }
        Event::Engine(view) => {
            if view.next_ik != app.engine.next_ik
                && let Some(next) = &view.next_ik
            {
                app.ik = Some(sort_ik_view(app, next));
            }
            app.engine = view;
            Vec::new()
        }
        Event::Recording { on, result } => {
            match result {
                Ok(dir) if on => {
                    app.recording = true;
                    let what = if app.engine.available {
                        "the frames the sort run looks at, its steps, the serial transcript"
                    } else {
                        "the serial transcript (no sort engine: no frames)"
                    };
                    app.log(Level::Info, format!("recording {what} into {dir}"));
                }
                Ok(dir) => {
                    app.recording = false;
                    app.log(
                        Level::Info,
                        format!("recording stopped: {dir} (visarm replay {dir} plays it back)"),
                    );
                }
                Err(e) => {
                    app.recording = false;
                    app.log(Level::Error, format!("recording: {e}"));
                }
            }
            Vec::new()
        }
        Event::CameraEnded(why) => {
            app.camera_fps = None;
            app.log(
                Level::Warn,
                format!("camera: {why}; the console goes on without new frames"),
            );
            Vec::new()
        }
        Event::Panicked { thread, message } => {
            app.log(
                Level::Error,
                format!("the {thread} thread failed: {message}"),
            );
            if thread == CAMERA_THREAD {
                // The arm does not need the camera: go on without it.
                app.camera_fps = None;
                app.log(
                    Level::Warn,
                    "the camera stopped; the console goes on without it",
                );
                Vec::new()
            } else {
                interrupt(app, "a thread failed")
            }
        }
    }
}

/// The simulated camera's thread name (`sim::camera`): the one thread the console can lose.
const CAMERA_THREAD: &str = "sim-camera";

fn on_key(app: &mut App, key: &KeyEvent) -> Vec<Effect> {
    if key.kind == KeyEventKind::Release {
        return Vec::new();
    }
    let action = app.keymap.action(key);
    if action == Some(KeyAction::Interrupt) {
        return interrupt(app, "Ctrl-C");
    }
    // The stop key stops the arm whatever the screen shows: a question up (quit, save, connect)
    // or the help is put away (a question answered "no", as any other key would) and the stop
    // latched. It never releases a latched stop from behind a question.
    if action == Some(KeyAction::SoftStop) && (app.prompt.is_some() || app.help) {
        app.help = false;
        let mut effects = match app.prompt.take() {
            Some(prompt) => answer(app, prompt, false),
            None => Vec::new(),
        };
        if !app.stop_latched {
            effects.extend(soft_stop(app));
        }
        return effects;
    }
    if let Some(prompt) = app.prompt.take() {
        // The connect key answers its own question: pressing it means "connect".
        let yes = key.code == KeyCode::Char(crate::config::console::CONFIRM)
            || (matches!(prompt, Prompt::Connect { .. }) && action == Some(KeyAction::Connect));
        return answer(app, prompt, yes);
    }
    if app.help {
        app.help = false;
        return Vec::new();
    }
    match action {
        Some(a) => on_action(app, a),
        None => Vec::new(),
    }
}

fn interrupt(app: &mut App, why: &str) -> Vec<Effect> {
    app.log(
        Level::Warn,
        format!("{why}: stopping at the next segment boundary and quitting"),
    );
    app.quit = true;
    vec![Effect::SoftStop, Effect::Quit]
}

fn answer(app: &mut App, prompt: Prompt, yes: bool) -> Vec<Effect> {
    match (prompt, yes) {
        (Prompt::Quit { .. }, true) => {
            app.quit = true;
            vec![Effect::SoftStop, Effect::Quit]
        }
        (Prompt::Save { offsets, .. }, true) => vec![Effect::Save(offsets)],
        (Prompt::Connect { port }, true) => {
            app.link = LinkStatus::Connecting;
            app.log(
                Level::Warn,
                format!("opening {port}: the Uno resets and every servo jumps to 0 deg"),
            );
            vec![Effect::Connect]
        }
        (Prompt::Quit { .. }, false) => {
            app.log(Level::Info, "quit cancelled");
            Vec::new()
        }
        (Prompt::Save { .. }, false) => {
            app.log(Level::Info, "save cancelled: nothing written");
            Vec::new()
        }
        (Prompt::Calibrate { .. }, yes) => super::calibrate::answer_start(app, yes),
        (Prompt::SaveCalibration { .. }, yes) => super::calibrate::answer_save(app, yes),
        (Prompt::Connect { .. }, false) => {
            let key = app.keymap.key_for(KeyAction::Connect);
            app.log(
                Level::Info,
                format!("not connected; press {key} to connect later"),
            );
            Vec::new()
        }
    }
}

fn on_action(app: &mut App, action: KeyAction) -> Vec<Effect> {
    if app.calibrating()
        && let Some(effects) = super::calibrate::while_calibrating(app, action)
    {
        return effects;
    }
    match action {
        KeyAction::Help => {
            app.help = true;
            Vec::new()
        }
        KeyAction::Quit => quit(app),
        KeyAction::Interrupt => interrupt(app, "Ctrl-C"),
        KeyAction::SelectJoint(j) => {
            app.selected = j;
            Vec::new()
        }
        KeyAction::PreviousJoint | KeyAction::NextJoint => {
            let i = app.selected.index();
            let n = Joint::ALL.len();
            let next = if action == KeyAction::NextJoint {
                (i + 1) % n
            } else {
                (i + n - 1) % n
            };
            app.selected = Joint::ALL.get(next).copied().unwrap_or(Joint::Base);
            Vec::new()
        }
        KeyAction::Minus => nudge(app, -1.0),
        KeyAction::Plus => nudge(app, 1.0),
        KeyAction::SmallerStep | KeyAction::LargerStep => {
            change_step(app, action == KeyAction::LargerStep);
            Vec::new()
        }
        KeyAction::Cartesian(axis, sign) => cartesian(app, axis, sign),
        KeyAction::Gripper => {
            let g = &app.config.gripper;
            let mid = 0.5 * (g.open_deg + g.closed_deg);
            let closing = (app.commanded_deg[5] - g.open_deg).abs() < (mid - g.open_deg).abs();
            let mut q = app.commanded_deg;
            q[5] = if closing { g.closed_deg } else { g.open_deg };
            let what = if closing {
                "close the gripper"
            } else {
                "open the gripper"
            };
            send_move(app, q, what)
        }
        KeyAction::Home | KeyAction::Survey => {
            let (pose, name) = if action == KeyAction::Home {
                (app.config.poses.home_deg, "home")
            } else {
                (app.config.poses.survey_deg, "survey")
            };
            let mut q = app.commanded_deg;
            q[..5].copy_from_slice(&pose);
            send_move(app, q, &format!("{name} pose"))
        }
        KeyAction::SoftStop => soft_stop(app),
        KeyAction::TuneOffsets => {
            app.mode = match app.mode {
                Mode::Jog => Mode::Tune,
                Mode::Tune => Mode::Jog,
            };
            let text = match app.mode {
                Mode::Tune => {
                    "offset tuning: ←/→ change the selected joint's offset; the arm \
                               re-moves to the same joint angles"
                }
                Mode::Jog => "jog mode: ←/→ jog the selected joint",
            };
            app.log(Level::Info, text);
            Vec::new()
        }
        KeyAction::SaveOffsets => {
            let offsets = app.unsaved_offsets();
            if offsets.is_empty() {
                app.log(
                    Level::Info,
                    "no offset differs from the config file: nothing to save",
                );
                Vec::new()
            } else {
                vec![Effect::PrepareSave(offsets)]
            }
        }
        KeyAction::Sort(key) => sort(app, key),
        KeyAction::Calibrate => super::calibrate::start(app),
        KeyAction::CalibrateAbort => Vec::new(),
        KeyAction::Record => vec![Effect::Record(!app.recording)],
        KeyAction::Register => register(app),
        KeyAction::TimeScale => time_scale(app),
        KeyAction::ResumeBus => {
            if matches!(app.link, LinkStatus::Halted { .. }) {
                app.log(Level::Info, "resuming the bus: reading the pose back");
                vec![Effect::Bus(BusCommand::Resume)]
            } else {
                app.log(Level::Info, "the bus is not halted: nothing to resume");
                Vec::new()
            }
        }
        KeyAction::Connect => connect(app),
        KeyAction::NextTab => {
            app.tab = app.tab.next(app.calibration.is_some());
            Vec::new()
        }
        KeyAction::LogOlder => {
            app.log.scroll_by(LOG_PAGE);
            Vec::new()
        }
        KeyAction::LogNewer => {
            app.log.scroll_by(-LOG_PAGE);
            Vec::new()
        }
        KeyAction::LogLatest => {
            app.log.scroll = 0;
            Vec::new()
        }
    }
}

/// `C`: open a real arm's port — the first time, or again after the link died (the device
/// vanished, or the bus is halted on a handle that no longer answers). The reset prompt first.
fn connect(app: &mut App) -> Vec<Effect> {
    let BackendKind::Serial { port } = &app.backend else {
        let key = app.keymap.key_for(KeyAction::ResumeBus);
        app.log(
            Level::Info,
            format!("the simulator is always connected; {key} resumes a halted bus"),
        );
        return Vec::new();
    };
    match &app.link {
        LinkStatus::NotConnected | LinkStatus::Halted { .. } | LinkStatus::Closed => {
            app.prompt = Some(Prompt::Connect { port: port.clone() });
        }
        LinkStatus::Connecting => app.log(Level::Info, "still connecting"),
        LinkStatus::Ready | LinkStatus::Moving { .. } => app.log(Level::Info, "already connected"),
    }
    Vec::new()
}

fn quit(app: &mut App) -> Vec<Effect> {
    let mut reasons = Vec::new();
    if app.is_moving() {
        reasons.push("the arm is moving (it stops at the next segment boundary)".to_string());
    }
    if app.calibrating() {
        reasons.push("a calibration is under way (nothing of it is written)".to_string());
    }
    let unsaved = app.unsaved_offsets();
    if !unsaved.is_empty() {
        let key = app.keymap.key_for(KeyAction::SaveOffsets);
        reasons.push(format!(
            "{} offset(s) are not saved ({key} saves)",
            unsaved.len()
        ));
    }
    if reasons.is_empty() {
        app.quit = true;
        return vec![Effect::SoftStop, Effect::Quit];
    }
    app.prompt = Some(Prompt::Quit {
        reason: reasons.join("; "),
    });
    Vec::new()
}

fn change_step(app: &mut App, larger: bool) {
    let step = |i: usize, len: usize| {
        if larger {
            (i + 1).min(len.saturating_sub(1))
        } else {
            i.saturating_sub(1)
        }
    };
    match app.mode {
        Mode::Jog => {
            app.jog_step = step(app.jog_step, app.config.console.jog_steps_deg.len());
            let text = format!(
                "jog step {} deg / {} mm",
                app.jog_step_deg(),
                app.cartesian_step_mm()
            );
            app.log(Level::Detail, text);
        }
        Mode::Tune => {
            app.offset_step = step(app.offset_step, app.config.console.offset_steps_deg.len());
            let text = format!("offset step {} deg", app.offset_step_deg());
            app.log(Level::Detail, text);
        }
    }
}

/// ←/→: one jog step of the selected joint, or (tuning) one offset step.
fn nudge(app: &mut App, sign: f64) -> Vec<Effect> {
    let joint = app.selected;
    match app.mode {
        Mode::Jog => {
            let mut q = app.commanded_deg;
            if let Some(v) = of_mut(&mut q, joint) {
                *v += sign * app.jog_step_deg();
            }
            let what = format!("jog {joint} {:+} deg", sign * app.jog_step_deg());
            send_move(app, q, &what)
        }
        Mode::Tune => {
            let old = app.offset_deg(joint);
            let new = round2(old + sign * app.offset_step_deg());
            if new.abs() > OFFSET_LIMIT_DEG {
                app.log(
                    Level::Warn,
                    format!(
                        "refused: joints.{joint}.offset_deg {new:+.2} is outside the allowed range \
                         -{OFFSET_LIMIT_DEG}..{OFFSET_LIMIT_DEG} deg"
                    ),
                );
                return Vec::new();
            }
            // The firmware takes whole degrees: a half-degree step may change nothing.
            let q = of(&app.commanded_deg, joint);
            let servo_before = app.servo_for(joint, q).round();
            app.config.joints.get_mut(joint).offset_deg = new;
            let same_servo = servo_before == app.servo_for(joint, q).round();
            let note = if same_servo {
                " (rounds to the same whole-degree servo angle: the arm does not move)"
            } else {
                ""
            };
            app.log(
                Level::Info,
                format!("{joint} offset {old:+.2} -> {new:+.2} deg (unsaved){note}"),
            );
            let q = app.commanded_deg;
            let moves = send_move(app, q, &format!("re-move {joint} with its new offset"));
            // The gate first: the re-move is planned with the new offset.
            let mut effects = vec![Effect::Retune];
            effects.extend(moves);
            if effects.len() == 1 {
                app.log(
                    Level::Info,
                    "the arm takes the new offset with the next move",
                );
            }
            effects
        }
    }
}

fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// Sends a move to joint angles `q` (q1..q5, gripper), after the console's own checks.
pub(super) fn send_move(app: &mut App, q: [f64; 6], what: &str) -> Vec<Effect> {
    match &app.link {
        LinkStatus::Ready | LinkStatus::Moving { .. } => {}
        LinkStatus::Halted { .. } => {
            let key = app.keymap.key_for(KeyAction::ResumeBus);
            app.log(
                Level::Warn,
                format!("{what}: not sent, the bus is halted (the pose is unknown); press {key} to resume"),
            );
            return Vec::new();
        }
        other => {
            let state = match other {
                LinkStatus::NotConnected => "not connected",
                LinkStatus::Connecting => "still connecting",
                _ => "closed",
            };
            app.log(Level::Warn, format!("{what}: not sent, the bus is {state}"));
            return Vec::new();
        }
    }
    if app.stop_latched {
        let key = app.keymap.key_for(KeyAction::SoftStop);
        app.log(
            Level::Warn,
            format!("{what}: not sent, the soft stop is latched ({key} releases it)"),
        );
        return Vec::new();
    }
    for joint in Joint::ALL {
        let j = app.config.joints.get(joint);
        let v = of(&q, joint);
        if !(j.min_deg..=j.max_deg).contains(&v) {
            app.log(
                Level::Warn,
                format!(
                    "{what}: refused, {joint} {v:.1} deg is outside its soft limits {}..{} deg \
                     (joints.{joint}); nothing sent",
                    j.min_deg, j.max_deg
                ),
            );
            return Vec::new();
        }
    }
    let id = app.next_move_id;
    app.next_move_id += 1;
    app.commanded_deg = q;
    app.in_flight = Some(id);
    let target = app.bus_target(&q);
    app.log(Level::Detail, format!("{}: {what}", move_name(id)));
    vec![Effect::Bus(BusCommand::Move { id, target })]
}

/// Space: latch the soft stop (the bus thread holds every move, whoever sends it, and the
/// sort run pauses), or release it. After the release the run goes on only on a step or run.
fn soft_stop(app: &mut App) -> Vec<Effect> {
    let key = app.keymap.key_for(KeyAction::SoftStop);
    if app.stop_latched {
        app.stop_latched = false;
        let text = if app.calibrating() {
            let step = app.keymap.key_for(KeyAction::Sort(SortKey::Step));
            let run = app.keymap.key_for(KeyAction::Sort(SortKey::Run));
            format!(
                "soft stop released: moves are sent again; the calibration goes on with {step} or {run}"
            )
        } else if app.engine.available {
            let step = app.keymap.key_for(KeyAction::Sort(SortKey::Step));
            let run = app.keymap.key_for(KeyAction::Sort(SortKey::Run));
            format!(
                "soft stop released: moves are sent again; the sort run goes on with {step} or {run}"
            )
        } else {
            "soft stop released: moves are sent again".to_string()
        };
        app.log(Level::Info, text);
        return vec![Effect::Bus(BusCommand::Release)];
    }
    app.stop_latched = true;
    let text = if app.is_moving() && app.on_our_firmware() {
        format!("soft stop: STOP halts the arm where it is; latched until {key}")
    } else if app.is_moving() {
        format!("soft stop: the arm halts at the next segment boundary; latched until {key}")
    } else {
        format!("soft stop latched: no move is sent until {key} releases it")
    };
    app.log(Level::Warn, text);
    let mut effects = vec![Effect::SoftStop];
    if app.engine.available {
        effects.push(Effect::Engine(SortKey::Pause));
    }
    if app.calibrating() {
        effects.push(Effect::Calibrate(
            super::calibration::CalibrateCommand::Key(SortKey::Pause),
        ));
    }
    effects
}

fn time_scale(app: &mut App) -> Vec<Effect> {
    let BackendKind::Sim { .. } = app.backend else {
        app.log(Level::Info, "time scale: only the simulator has one");
        return Vec::new();
    };
    let scales = &app.config.console.time_scales;
    if scales.is_empty() {
        return Vec::new();
    }
    app.time_scale_index = (app.time_scale_index + 1) % scales.len();
    let scale = scales.get(app.time_scale_index).copied().unwrap_or(1.0);
    app.backend = BackendKind::Sim { time_scale: scale };
    app.log(
        Level::Info,
        format!(
            "simulator time scale {scale} ({:.3}x real time)",
            1.0 / scale
        ),
    );
    vec![Effect::SetTimeScale(scale)]
}

fn sort(app: &mut App, key: SortKey) -> Vec<Effect> {
    if !app.engine.available {
        let name = match key {
            SortKey::Step => "step",
            SortKey::Run => "run",
            SortKey::Pause => "pause",
            SortKey::Abort => "abort",
        };
        app.log(
            Level::Info,
            format!("sort {name}: the sort engine is not available yet"),
        );
        return Vec::new();
    }
    vec![Effect::Engine(key)]
}

/// The approach pitch of a tool pose as the IK counts it: degrees below horizontal, measured
/// outwards (90 straight down); `None` when the tool point is on the base axis.
fn approach_pitch_deg(tool: &crate::kinematics::ToolPose) -> Option<f64> {
    let p = tool.position_mm;
    let radial = p.x.hypot(p.y);
    if radial < 1.0 {
        return None;
    }
    let outward = (tool.approach.x * p.x + tool.approach.y * p.y) / radial;
    Some((-tool.approach.z).atan2(outward).to_degrees())
}

fn cartesian(app: &mut App, axis: Axis, sign: i8) -> Vec<Effect> {
    let step = app.cartesian_step_mm() * f64::from(sign);
    let tool = app.tool();
    let mut target = [tool.position_mm.x, tool.position_mm.y, tool.position_mm.z];
    let k = match axis {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    };
    if let Some(v) = target.get_mut(k) {
        *v += step;
    }
    let from = app.arm_joints();
    let label = format!("tool {}{step:+} mm", axis_name(axis));
    let pitch = approach_pitch_deg(&tool);
    // Keep the approach while jogging; only when that is impossible sweep the pitch.
    let mut solution = app.arm.solve(target, pitch, Some(&from));
    let mut note = String::new();
    if solution.chosen.is_none() && pitch.is_some() {
        let swept = app.arm.solve(target, None, Some(&from));
        if let Some(c) = swept.chosen_candidate() {
            note = format!(
                " (the approach changes from {:.1} to {:.1} deg)",
                pitch.unwrap_or(0.0),
                c.pitch_deg
            );
            solution = swept;
        }
    }
    let [x, y, z] = target;
    let chosen = solution
        .chosen_candidate()
        .and_then(|c| c.joints_deg.map(|q| (q, c.branch)));
    let summary = rejection_summary(&solution);
    app.ik = Some(IkView {
        label: label.clone(),
        solution,
    });
    match chosen {
        Some((q, branch)) => {
            let mut next = app.commanded_deg;
            next[..4].copy_from_slice(&q[..4]);
            // The roll turns about the approach axis: it does not move the tool point.
            let what = format!("{label} to ({x:.1}, {y:.1}, {z:.1}) mm, {branch}{note}");
            send_move(app, next, &what)
        }
        None => {
            app.log(
                Level::Warn,
                format!(
                    "{label}: refused, ({x:.1}, {y:.1}, {z:.1}) mm has no usable IK candidate: \
                     {summary}; nothing sent"
                ),
            );
            Vec::new()
        }
    }
}

/// `out of reach ×270, shoulder limit ×73`: why the candidates were rejected.
pub fn rejection_summary(solution: &IkSolution) -> String {
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    for r in solution
        .candidates
        .iter()
        .filter_map(|c| c.rejected.as_ref())
    {
        *reasons.entry(r.kind()).or_default() += 1;
    }
    let mut parts: Vec<(String, usize)> = reasons.into_iter().collect();
    parts.sort_by_key(|p| std::cmp::Reverse(p.1));
    parts
        .iter()
        .map(|(r, n)| format!("{r} x{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn fmt_pose(pose: &ServoDeg) -> String {
    pose.iter()
        .map(|a| a.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

fn on_bus(app: &mut App, event: BusEvent) {
    match event {
        BusEvent::Connected { pose, how, .. } => {
            app.link = LinkStatus::Ready;
            app.pose = Some(pose);
            app.commanded_deg = app.joints_from_pose(&pose);
            app.in_flight = None;
            app.log(
                Level::Info,
                format!(
                    "connected ({how}): servo angles {}; nothing moved",
                    fmt_pose(&pose)
                ),
            );
        }
        BusEvent::Refused { id, refusal } => {
            end_move(app, id);
            resync_commanded(app);
            app.log(
                Level::Warn,
                format!("{} {refusal}; nothing sent", move_name(id)),
            );
        }
        BusEvent::Held { id } => {
            end_move(app, id);
            resync_commanded(app);
            let key = app.keymap.key_for(KeyAction::SoftStop);
            app.log(
                Level::Warn,
                format!(
                    "{} held: the soft stop is latched ({key} releases it); nothing sent",
                    move_name(id)
                ),
            );
        }
        BusEvent::Sending {
            id,
            index,
            of,
            line,
        } => {
            app.link = LinkStatus::Moving {
                id,
                done: index.saturating_sub(1),
                of,
            };
            app.log(Level::Detail, format!("sent {line} ({index}/{of})"));
        }
        BusEvent::Superseded { id } => {
            app.log(
                Level::Detail,
                format!(
                    "{} dropped before it started (a newer move or a stop replaced it)",
                    move_name(id)
                ),
            );
        }
        BusEvent::Firmware { id } => {
            match &id {
                FirmwareId::Visarm { reset, pca_ok, .. } => {
                    app.log(Level::Info, format!("firmware: {id} (last reset: {reset})"));
                    if !pca_ok {
                        app.log(
                            Level::Warn,
                            "firmware: no PCA9685 answered on the I2C bus: the servos will not \
                             move (check the driver board's power and its SDA/SCL wires)",
                        );
                    }
                }
                FirmwareId::Original => app.log(Level::Info, format!("firmware: {id}")),
            }
            app.firmware = Some(id.to_string());
        }
        BusEvent::StopLatency { id, ms } => {
            app.stop_latency = Some(crate::tui::state::StopLatency::Measured(ms));
            app.log(
                Level::Info,
                format!(
                    "{}: the firmware halted {ms} ms after the stop",
                    move_name(id)
                ),
            );
        }
        BusEvent::MoveStarted { id, plan } => {
            if !app.on_our_firmware() {
                app.stop_latency = Some(crate::tui::state::StopLatency::AtMost(
                    plan.worst_stop_latency_ms(),
                ));
            }
            app.link = LinkStatus::Moving {
                id,
                done: 0,
                of: plan.segments().len(),
            };
            // The sort run's move (the console's own ids are below its range): its target is
            // what the arm is commanded to now, so the joints panel shows it and the next jog
            // starts there.
            if id >= crate::sort::live::FIRST_MOVE_ID && !plan.is_empty() {
                app.commanded_deg = app.joints_from_pose(&plan.target());
            }
            let text = if app.on_our_firmware() {
                format!(
                    "{}: one timed MOVE of {} ms or more; STOP halts it within a frame",
                    move_name(id),
                    plan.timed().ms()
                )
            } else {
                format!(
                    "{}: {} segment(s), {} ms modelled; a stop lands within {} ms",
                    move_name(id),
                    plan.segments().len(),
                    plan.total_ms(),
                    plan.worst_stop_latency_ms()
                )
            };
            app.log(Level::Detail, text);
        }
        // The send was logged when it went out (`Sending`); the read-back only moves the pose.
        BusEvent::Segment {
            id,
            index,
            of,
            pose,
            ..
        } => {
            app.pose = Some(pose);
            app.link = LinkStatus::Moving {
                id,
                done: index,
                of,
            };
        }
        BusEvent::MoveDone { id, pose } => {
            app.pose = Some(pose);
            app.link = LinkStatus::Ready;
            end_move(app, id);
            app.log(Level::Detail, format!("{} done", move_name(id)));
        }
        BusEvent::Stopped { id, pose } => {
            app.pose = Some(pose);
            app.link = LinkStatus::Ready;
            app.in_flight = None;
            app.commanded_deg = app.joints_from_pose(&pose);
            app.log(
                Level::Warn,
                format!(
                    "{} stopped {}; the arm stands at servo {}",
                    move_name(id),
                    if app.on_our_firmware() {
                        "mid-move (STOP)"
                    } else {
                        "between segments"
                    },
                    fmt_pose(&pose)
                ),
            );
        }
        BusEvent::Angles { pose, .. } => {
            app.pose = Some(pose);
        }
        BusEvent::Fault {
            id,
            error,
            pose_known,
        } => {
            app.in_flight = None;
            let which = id
                .map(|i| format!("{}: ", move_name(i)))
                .unwrap_or_default();
            app.log(
                Level::Error,
                format!("{which}bus fault [{}]: {error}", error.kind()),
            );
            if pose_known {
                if matches!(app.link, LinkStatus::Moving { .. }) {
                    app.link = LinkStatus::Ready;
                }
                resync_commanded(app);
            } else {
                app.pose = None;
                app.link = LinkStatus::Halted {
                    reason: error.to_string(),
                };
                let key = app.keymap.key_for(KeyAction::ResumeBus);
                // A port that fails to read or write may be a device that is gone: resuming
                // retries the same handle, connecting opens the path again.
                let reopen = match (&error, &app.backend) {
                    (BusError::Io(_), BackendKind::Serial { .. }) => format!(
                        " (if the device is gone, {} opens the port again)",
                        app.keymap.key_for(KeyAction::Connect)
                    ),
                    _ => String::new(),
                };
                app.log(
                    Level::Warn,
                    format!(
                        "the pose is unknown: nothing is sent until {key} resumes the bus{reopen}"
                    ),
                );
            }
        }
        BusEvent::Closed => {
            app.link = LinkStatus::Closed;
            app.in_flight = None;
            app.log(Level::Warn, "the servo bus thread ended");
        }
    }
}

/// A move ended: it is no longer in flight, unless a newer one is.
fn end_move(app: &mut App, id: u64) {
    if app.in_flight == Some(id) {
        app.in_flight = None;
    }
    if matches!(app.link, LinkStatus::Moving { id: m, .. } if m == id) {
        app.link = LinkStatus::Ready;
    }
}

/// What was asked did not happen: the commanded angles fall back to the pose.
fn resync_commanded(app: &mut App) {
    if let Some(pose) = app.pose
        && app.in_flight.is_none()
    {
        app.commanded_deg = app.joints_from_pose(&pose);
    }
}

/// `move #3` for the operator's own moves, `sort move #3` for the run's (their ids start far
/// above, see [`crate::sort::live::FIRST_MOVE_ID`]).
fn move_name(id: crate::servo::MoveId) -> String {
    if let Some(k) = id.checked_sub(super::calibration_run::FIRST_MOVE_ID) {
        return format!("calibration move #{}", k + 1);
    }
    match id.checked_sub(crate::sort::live::FIRST_MOVE_ID) {
        Some(k) => format!("sort move #{}", k + 1),
        None => format!("move #{id}"),
    }
}

/// The empty-board registration: only with the eyes attached, at the survey pose, standing.
fn register(app: &mut App) -> Vec<Effect> {
    if !app.engine.available {
        app.log(
            Level::Warn,
            "no camera, no registration: the board is registered from a camera frame",
        );
        return Vec::new();
    }
    let q = app.arm_joints();
    let at_survey = q
        .iter()
        .zip(&app.config.poses.survey_deg)
        .all(|(a, b)| (a - b).abs() < SURVEY_TOLERANCE_DEG);
    if !at_survey || app.is_moving() {
        let key = app.keymap.key_for(KeyAction::Survey);
        app.log(
            Level::Warn,
            format!(
                "registration needs the arm standing at the survey pose with the board empty: press {key} first"
            ),
        );
        return Vec::new();
    }
    app.log(
        Level::Info,
        "registering the empty board from the next frame",
    );
    vec![Effect::Register(q)]
}

/// Commanded joints this close to `poses.survey_deg` are at the survey pose, deg.
const SURVEY_TOLERANCE_DEG: f64 = 0.5;

/// The IK table of the sort run's next move: the question the planner asked, from where the
/// arm is commanded now, with the engine's candidate marked as the chosen one.
fn sort_ik_view(app: &App, next: &super::engine::NextIk) -> IkView {
    let from = app.arm_joints();
    let mut solution = app
        .arm
        .solve(next.tool_mm, next.choice.asked_pitch_deg, Some(&from));
    if next.choice.index < solution.candidates.len() {
        solution.chosen = Some(next.choice.index);
    }
    IkView {
        label: next.label.clone(),
        solution,
    }
}
