//! The console's loop: the main thread owns the terminal and the state; keys, signals, the
//! servo bus, the simulator's truth and the camera arrive over channels into one `select!`.
//! It never waits on the bus: a 2.5 s segment runs on the bus thread while keys keep coming.

use super::error::ConsoleError;
use super::event::{Effect, Event};
use super::live_detect::LiveDetector;
use super::log::{Level, wall_ms};
use super::log_file::LogFile;
use super::recording::session_name;
use super::save_diff::save_diff;
use super::sort_link::SortLink;
use super::sort_thread::{SortInput, SortNews, SortSetup, SortThread};
use super::state::{App, BackendKind};
use super::theme::Theme;
use super::threads::{route_panics, spawn_input, spawn_signals};
use super::ui;
use super::update::update;
use super::watch::{CameraRate, TruthAverage, camera_rate, on_tick};
use crate::camera::Frame as CameraFrame;
use crate::camera::feed::{CameraFeed, Clock};
use crate::config::{Config, edit};
use crate::record::RecordingTransport;
use crate::record::transcript::TranscriptSink;
use crate::servo::{BusCommand, BusEvent, BusSettings, BusWorker, Gate, SerialTransport};
use crate::sim::backend::{SimOptions, SimRig, Truth};
use crate::sim::camera::SimSource;
use crate::sim::clock::SimClock;
use crate::sim::render::{RenderOptions, Renderer};
use crossbeam_channel::{Receiver, never, select, tick, unbounded};
use ratatui::crossterm::terminal::{BeginSynchronizedUpdate, EndSynchronizedUpdate};
use ratatui::crossterm::{execute, queue};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

#[derive(Debug, Clone, PartialEq)]
pub enum BackendChoice {
    Sim {
        time_scale: f64,
    },
    /// A real arm (or a `visarm sim device --pty` running at `time_scale`).
    Serial {
        port: String,
        time_scale: f64,
    },
}

pub struct Options {
    pub config: Config,
    pub config_path: PathBuf,
    pub backend: BackendChoice,
    /// `--camera DEVICE|DIR`: a real camera or a folder/recording instead of the simulated one.
    pub camera: Option<String>,
    pub log_file: PathBuf,
}

/// The simulator's handles the loop keeps after the rig moved into the bus thread.
struct SimHandles {
    truth: Truth,
    clock: SimClock,
    camera: Option<SimSource>,
}

/// Where the console's frames come from, the clock the sort run and the frames share, and
/// the serial transcript a recording drains.
struct Eyes {
    clock: Clock,
    /// `--camera`: a real camera or a folder, on its own thread.
    feed: Option<CameraFeed>,
    transcript: TranscriptSink,
}

/// Recordings go under `./recordings/` (a checkout's own folder when run from it).
const RECORDINGS_DIR: &str = "recordings";

/// Runs the console until the operator quits, a signal arrives or the terminal goes away.
pub fn run(options: Options) -> Result<(), ConsoleError> {
    let mut log_file = LogFile::open(&options.log_file)?;
    log_file.note(&format!(
        "started, pid {}, config {}",
        std::process::id(),
        options.config_path.display()
    ));
    let config = options.config;
    let backend = match &options.backend {
        BackendChoice::Sim { time_scale } => BackendKind::Sim {
            time_scale: *time_scale,
        },
        BackendChoice::Serial { port, .. } => BackendKind::Serial { port: port.clone() },
    };
    let mut app = App::new(
        config.clone(),
        options.config_path.clone(),
        backend,
        wall_ms(),
    );
    let external_camera = options.camera.is_some();
    let transcript: TranscriptSink = Arc::new(std::sync::Mutex::new(None));
    let (mut worker, sim) = match &options.backend {
        BackendChoice::Sim { time_scale } => {
            let (w, s) = start_sim(&config, *time_scale, !external_camera, &transcript)?;
            (Some(w), Some(s))
        }
        BackendChoice::Serial { port, .. } => {
            app.prompt = Some(super::state::Prompt::Connect { port: port.clone() });
            (None, None)
        }
    };
    match &options.backend {
        BackendChoice::Sim { .. } => app.log(
            super::log::Level::Info,
            "built-in simulator: connecting (nothing moves on connect)",
        ),
        BackendChoice::Serial { .. } => app.log(
            super::log::Level::Warn,
            "real arm: opening the port resets the Uno and every servo jumps to 0 deg; answer y to connect",
        ),
    }

    let clock: Clock = match &sim {
        Some(s) => {
            let c = s.clock.clone();
            Arc::new(move || c.now_ms())
        }
        None => {
            let origin = Instant::now();
            Arc::new(move || u64::try_from(origin.elapsed().as_millis()).unwrap_or(u64::MAX))
        }
    };
    let feed = match &options.camera {
        Some(spec) => {
            let period_ms = 1000 / u64::from(config.console.camera_fps.max(1));
            let source =
                crate::camera::open_spec(spec, &config.camera, period_ms).map_err(|source| {
                    ConsoleError::Camera {
                        spec: spec.clone(),
                        source,
                    }
                })?;
            app.log(
                super::log::Level::Info,
                format!("camera: {spec} (the sort engine's eyes)"),
            );
            let feed = CameraFeed::spawn(source, Duration::from_millis(period_ms), clock.clone())
                .map_err(|source| ConsoleError::Camera {
                spec: spec.clone(),
                source,
            })?;
            Some(feed)
        }
        None => None,
    };
    let mut eyes = Eyes {
        clock,
        feed,
        transcript,
    };

    let (event_tx, event_rx) = unbounded::<Event>();
    let input_stop = Arc::new(AtomicBool::new(false));
    spawn_input(event_tx.clone(), input_stop.clone())?;
    spawn_signals(event_tx.clone())?;

    let mut terminal = ratatui::try_init().map_err(ConsoleError::Terminal)?;
    route_panics(event_tx.clone());
    let theme = Theme::from_env();
    let result = event_loop(
        &mut terminal,
        &mut app,
        &theme,
        &event_rx,
        &mut worker,
        sim.as_ref(),
        &eyes,
        &mut log_file,
        &config,
        &options.backend,
    );
    // Stop first, then give the terminal back, then wait for the bus to reach a boundary.
    if let Some(w) = &worker {
        w.stop();
    }
    input_stop.store(true, Ordering::Relaxed);
    if let Err(e) = ratatui::try_restore() {
        // The terminal may be gone (SSH dropped): nothing to print to, only the file.
        log_file.note(&format!("cannot restore the terminal: {e}"));
    }
    if let Some(w) = worker.take() {
        // Only a move has a segment boundary to wait for; connecting or idle, nothing moves.
        let wait = match app.link {
            super::state::Link::Moving { .. } => quit_wait(&config, &options.backend),
            _ => IDLE_QUIT_WAIT,
        };
        for e in w.shutdown_within(wait) {
            update(&mut app, Event::Bus(e));
        }
    }
    if let Some(f) = eyes.feed.as_mut() {
        f.stop();
    }
    drop(sim);
    // Panics print again as usual now that the screen is the shell's.
    drop(std::panic::take_hook());
    log_file.sync(&app);
    log_file.stopped(&app);
    result
}

/// How long quitting waits for the bus to reach a segment boundary: the longest segment and
/// its reply margin at the time scale, at most [`QUIT_WAIT_MAX`].
fn quit_wait(config: &Config, backend: &BackendChoice) -> Duration {
    let scale = match backend {
        BackendChoice::Sim { time_scale } | BackendChoice::Serial { time_scale, .. } => *time_scale,
    };
    let ms = (config.safety.max_segment_ms + config.serial.reply_margin_ms) as f64 * scale.max(0.0);
    Duration::from_secs_f64(ms / 1000.0).min(QUIT_WAIT_MAX)
}

/// Idle or connecting, how long quitting gives the bus thread to end by itself.
const IDLE_QUIT_WAIT: Duration = Duration::from_millis(250);

/// Past this the console exits without the bus thread (the firmware ends its `SET` itself).
const QUIT_WAIT_MAX: Duration = Duration::from_secs(5);

fn start_sim(
    config: &Config,
    time_scale: f64,
    with_camera: bool,
    transcript: &TranscriptSink,
) -> Result<(BusWorker, SimHandles), ConsoleError> {
    let mut sim_options = match &config.sim {
        Some(sim) => SimOptions::from_sim(sim),
        None => return Err(crate::sim::backend::SimError::NoSimSection.into()),
    };
    sim_options.time_scale = Some(time_scale);
    let rig = SimRig::new(config, &sim_options)?;
    let truth = rig.truth();
    let clock = rig.clock();
    let camera = match (&config.sim, config.console.camera_fps) {
        (Some(sim), fps) if fps > 0 && with_camera => {
            let renderer = Arc::new(Renderer::new(config)?);
            rig.camera(renderer, RenderOptions::from_config(&sim.render), fps)
                .ok()
        }
        _ => None,
    };
    // The rig's clock is the transport's: the timing model needs no time scale.
    let worker = BusWorker::spawn(
        RecordingTransport::shared(rig, transcript.clone()),
        BusSettings::from_config(config),
        Gate::from_config(config),
    )
    .map_err(ConsoleError::Bus)?;
    Ok((
        worker,
        SimHandles {
            truth,
            clock,
            camera,
        },
    ))
}

#[allow(clippy::too_many_arguments)]
fn event_loop(
    terminal: &mut ratatui::DefaultTerminal,
    app: &mut App,
    theme: &Theme,
    events: &Receiver<Event>,
    worker: &mut Option<BusWorker>,
    sim: Option<&SimHandles>,
    eyes: &Eyes,
    log_file: &mut LogFile,
    config: &Config,
    backend: &BackendChoice,
) -> Result<(), ConsoleError> {
    let frame_gap = Duration::from_millis(1000 / u64::from(config.console.max_fps.max(1)));
    let ticker = tick(Duration::from_millis(config.console.tick_ms));
    let chain = app.arm.chain.clone();
    let no_frames = never::<CameraFrame>();
    let no_end = never::<crate::camera::CameraError>();
    let frames = match (&eyes.feed, sim.and_then(|s| s.camera.as_ref())) {
        (Some(feed), _) => feed.frames(),
        (None, Some(camera)) => camera.frames(),
        (None, None) => &no_frames,
    };
    let mut camera_end = eyes.feed.as_ref().map_or(&no_end, |f| f.ended());
    let has_camera = eyes.feed.is_some() || sim.is_some_and(|s| s.camera.is_some());
    let mut rate = CameraRate::default();
    let mut average = TruthAverage::default();
    // The sort engine runs wherever there is a camera to be its eyes, on its own thread.
    let link = if has_camera {
        match SortLink::new(config, eyes.clock.clone()) {
            Ok(link) => Some(link),
            Err(e) => {
                app.log(Level::Warn, format!("sort engine unavailable: {e}"));
                None
            }
        }
    } else {
        None
    };
    let frame_count = Arc::new(AtomicU64::new(0));
    let sort = SortThread::spawn(
        link,
        SortSetup {
            frames: frames.clone(),
            tick_ms: config.console.tick_ms,
            frame_count: frame_count.clone(),
            transcript: eyes.transcript.clone(),
            recordings: PathBuf::from(RECORDINGS_DIR),
            live: live_detector(app, config, has_camera),
            clock: eyes.clock.clone(),
        },
    )
    .map_err(ConsoleError::Thread)?;
    let mut dirty = true;
    let mut last_draw: Option<Instant> = None;
    loop {
        let due = last_draw.map_or(Duration::ZERO, |t| frame_gap.saturating_sub(t.elapsed()));
        if dirty && due.is_zero() {
            draw(terminal, app, theme)?;
            dirty = false;
            last_draw = Some(Instant::now());
        }
        let no_bus = never::<BusEvent>();
        let bus = worker.as_ref().map_or(&no_bus, |w| w.events());
        let wait = if dirty {
            due
        } else {
            Duration::from_secs(3600)
        };
        let event = select! {
            recv(events) -> e => match e {
                Ok(e) => Some(e),
                Err(_) => return Ok(()),
            },
            recv(bus) -> e => e.ok().map(|e| {
                sort.send(SortInput::Bus(e.clone()));
                Event::Bus(e)
            }),
            recv(sort.news()) -> news => match news {
                Ok(SortNews::Bus(commands)) => {
                    send_all(worker, commands);
                    None
                }
                // A recording starts with the pose read back, so that its transcript can be
                // told again from where the arm stood.
                Ok(news @ SortNews::Recording { on: true, result: Ok(_) }) => {
                    send_all(worker, vec![BusCommand::Get]);
                    Some(news_event(news))
                }
                Ok(news) => Some(news_event(news)),
                Err(_) => None,
            },
            recv(camera_end) -> e => {
                camera_end = &no_end;
                e.ok().map(|e| Event::CameraEnded(e.to_string()))
            }
            recv(ticker) -> _ => {
                rate.frames += u32::try_from(frame_count.swap(0, Ordering::Relaxed)).unwrap_or(u32::MAX);
                camera_rate(has_camera, &mut rate)
                    .or_else(|| on_tick(app, sim.map(|s| &s.truth), &chain, &mut average))
            }
            default(wait) => None,
        };
        let Some(event) = event else {
            continue;
        };
        app.now_ms = wall_ms();
        let mut effects: std::collections::VecDeque<Effect> = update(app, event).into();
        dirty = true;
        while let Some(effect) = effects.pop_front() {
            match effect {
                Effect::Record(on) => {
                    sort.send(SortInput::Record {
                        on,
                        config: Box::new(app.config.clone()),
                        name: session_name(wall_ms()),
                    });
                }
                Effect::Register(q) => {
                    sort.send(SortInput::Register(q));
                }
                Effect::Retune => {
                    let gate = Gate::from_config(&app.config);
                    send_all(worker, vec![BusCommand::SetGate(Box::new(gate))]);
                    sort.send(SortInput::Retune(Box::new(app.config.clone())));
                }
                Effect::Engine(key) => {
                    sort.send(SortInput::Key(key));
                }
                effect => {
                    if let Some(e) = perform(effect, app, worker, sim, eyes, backend) {
                        effects.extend(update(app, e));
                    }
                }
            }
        }
        log_file.sync(app);
        if app.quit {
            if app.recording {
                close_recording(app, &sort);
                log_file.sync(app);
            }
            return Ok(());
        }
    }
}

/// Live detections wherever there is a camera, unless `console.live_detect_hz` is 0.
fn live_detector(app: &mut App, config: &Config, has_camera: bool) -> Option<LiveDetector> {
    if !has_camera {
        return None;
    }
    match LiveDetector::new(config) {
        Ok(live) => live,
        Err(e) => {
            app.log(Level::Warn, format!("live detections unavailable: {e}"));
            None
        }
    }
}

/// How long quitting waits for a recording to write its last files, wall time.
const RECORDING_CLOSE_WAIT: Duration = Duration::from_secs(5);

/// Quitting while recording: the sort thread writes the rest and says where it went.
fn close_recording(app: &mut App, sort: &SortThread) {
    sort.send(SortInput::Record {
        on: false,
        config: Box::new(app.config.clone()),
        name: String::new(),
    });
    let deadline = Instant::now() + RECORDING_CLOSE_WAIT;
    while let Ok(news) = sort.news().recv_deadline(deadline) {
        if let SortNews::Recording { .. } = news {
            update(app, news_event(news));
            return;
        }
    }
    app.log(
        Level::Warn,
        "the recording did not close in time: its last steps may be missing",
    );
}

/// The sort thread's news (other than bus commands) as a console event.
fn news_event(news: SortNews) -> Event {
    match news {
        SortNews::Log(lines) => Event::SortLog(lines),
        SortNews::View(view) => Event::Engine(view),
        SortNews::Recording { on, result } => Event::Recording { on, result },
        SortNews::Live(live) => Event::Live(live),
        SortNews::Bus(_) => Event::Tick,
    }
}

fn draw(
    terminal: &mut ratatui::DefaultTerminal,
    app: &App,
    theme: &Theme,
) -> Result<(), ConsoleError> {
    queue!(terminal.backend_mut(), BeginSynchronizedUpdate).map_err(ConsoleError::Terminal)?;
    terminal
        .draw(|frame| ui::render(frame, app, theme))
        .map_err(ConsoleError::Terminal)?;
    execute!(terminal.backend_mut(), EndSynchronizedUpdate).map_err(ConsoleError::Terminal)?;
    Ok(())
}

fn send_all(worker: &Option<BusWorker>, commands: Vec<BusCommand>) {
    if let Some(w) = worker {
        for c in commands {
            w.send(c);
        }
    }
}

/// Does what `update` asked; what comes of it right away is another event.
fn perform(
    effect: Effect,
    app: &mut App,
    worker: &mut Option<BusWorker>,
    sim: Option<&SimHandles>,
    eyes: &Eyes,
    backend: &BackendChoice,
) -> Option<Event> {
    match effect {
        Effect::Bus(command) => {
            if let Some(w) = worker {
                w.send(command);
            }
            None
        }
        Effect::SoftStop => {
            if let Some(w) = worker {
                w.stop();
            }
            None
        }
        Effect::SetTimeScale(scale) => {
            if let Some(s) = sim {
                s.clock.set_time_scale(Some(scale));
            }
            None
        }
        Effect::PrepareSave(offsets) => Some(Event::SaveDiff {
            diff: save_diff(&app.config_path, &offsets),
            offsets,
        }),
        Effect::Save(offsets) => Some(Event::Saved {
            result: edit::save_offsets(&app.config_path, &offsets)
                .map(|backup| backup.display().to_string())
                .map_err(|e| e.to_string()),
            offsets,
        }),
        Effect::Connect => {
            let BackendChoice::Serial { port, time_scale } = backend else {
                return None;
            };
            match connect_serial(port, *time_scale, &app.config, &eyes.transcript) {
                Ok(w) => {
                    // A latched stop holds on the new link too.
                    if app.stop_latched {
                        w.stop();
                    }
                    // The old link's thread may still wait on a dead handle: let it end on
                    // its own instead of joining it here.
                    if let Some(old) = worker.replace(w) {
                        let _ = std::thread::Builder::new()
                            .name("servo-bus-close".into())
                            .spawn(move || drop(old));
                    }
                    None
                }
                Err(e) => Some(Event::ConnectFailed(e)),
            }
        }
        // The loop hands the sort keys to the attached engine; without one `update` never asks.
        Effect::Engine(_) | Effect::Retune | Effect::Record(_) | Effect::Register(_) => None,
        Effect::Quit => None,
    }
}

fn connect_serial(
    port: &str,
    time_scale: f64,
    config: &Config,
    transcript: &TranscriptSink,
) -> Result<BusWorker, String> {
    let transport =
        SerialTransport::from_config(port, &config.serial).map_err(|e| e.to_string())?;
    // Later opens (a one-shot `visarm arm`) must not reset the board again.
    transport
        .clear_hang_up_on_close()
        .map_err(|e| format!("{port}: cannot clear HUPCL: {e}"))?;
    BusWorker::spawn(
        RecordingTransport::shared(transport, transcript.clone()),
        BusSettings::from_config(config).with_time_scale(time_scale),
        Gate::from_config(config),
    )
    .map_err(|e| e.to_string())
}
