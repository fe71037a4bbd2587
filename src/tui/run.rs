//! The console's wiring: opens the log file, the backend (the simulator, or a real arm's
//! connect question), the camera and the helper threads, hands them to the loop
//! ([`super::event_loop`]) and, when it ends, stops the arm, gives the terminal back and waits
//! for the bus to reach a segment boundary.

use super::console::{Console, SimHandles};
use super::error::ConsoleError;
use super::event::Event;
use super::event_loop;
use super::log::wall_ms;
use super::log_file::LogFile;
use super::options::{BackendChoice, Options};
use super::state::{App, BackendKind};
use super::theme::Theme;
use super::threads::{route_panics, spawn_input, spawn_signals};
use super::update::update;
use crate::camera::feed::{CameraFeed, Clock};
use crate::config::Config;
use crate::record::RecordingTransport;
use crate::record::transcript::TranscriptSink;
use crate::servo::{BusSettings, BusWorker, Gate};
use crate::sim::backend::{SimOptions, SimRig};
use crate::sim::render::Renderer;
use crossbeam_channel::unbounded;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Runs the console until the operator quits, a signal arrives or the terminal goes away.
pub fn run(options: Options) -> Result<(), ConsoleError> {
    let mut log_file = LogFile::open(&options.log_file)?;
    log_file.note(&format!(
        "started, pid {}, config {}",
        std::process::id(),
        options.config_path.display()
    ));
    // From here on every thread's `tracing` events are log lines (the bus starts below).
    let (event_tx, event_rx) = unbounded::<Event>();
    if !super::log_layer::install(event_tx.clone()) {
        log_file.note("another tracing subscriber is installed: other threads' events go there");
    }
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
    let (worker, sim) = match &options.backend {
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

    let clock = shared_clock(sim.as_ref());
    let feed = match &options.camera {
        Some(spec) => Some(open_camera(spec, &config, &clock, &mut app)?),
        None => None,
    };
    let input_stop = Arc::new(AtomicBool::new(false));
    spawn_input(event_tx.clone(), input_stop.clone())?;
    spawn_signals(event_tx.clone())?;

    let mut terminal = ratatui::try_init().map_err(ConsoleError::Terminal)?;
    route_panics(event_tx.clone());
    let mut console = Console {
        app,
        config,
        backend: options.backend,
        theme: Theme::from_env(),
        worker,
        sim,
        clock,
        feed,
        transcript,
        log_file,
    };
    let result = event_loop::run(&mut console, &mut terminal, &event_rx);
    shut_down(console, &input_stop);
    result
}

/// After the loop: stop first, then give the terminal back, then wait for the bus to reach a
/// boundary; the log file gets the last entries.
fn shut_down(mut console: Console, input_stop: &AtomicBool) {
    // Stop first, then give the terminal back, then wait for the bus to reach a boundary.
    if let Some(w) = &console.worker {
        w.stop();
    }
    input_stop.store(true, Ordering::Relaxed);
    if let Err(e) = ratatui::try_restore() {
        // The terminal may be gone (SSH dropped): nothing to print to, only the file.
        console
            .log_file
            .note(&format!("cannot restore the terminal: {e}"));
    }
    if let Some(w) = console.worker.take() {
        // Only a move has a segment boundary to wait for; connecting or idle, nothing moves.
        let wait = match console.app.link {
            super::state::LinkStatus::Moving { .. } => quit_wait(&console.config, &console.backend),
            _ => IDLE_QUIT_WAIT,
        };
        for e in w.shutdown_within(wait) {
            update(&mut console.app, Event::Bus(e));
        }
    }
    if let Some(f) = console.feed.as_mut() {
        f.stop();
    }
    drop(console.sim.take());
    // Panics print again as usual now that the screen is the shell's.
    drop(std::panic::take_hook());
    console.log_file.sync(&console.app);
    console.log_file.stopped(&console.app);
}

/// The clock the sort run and the frames share: the simulator's, else the wall's since now.
fn shared_clock(sim: Option<&SimHandles>) -> Clock {
    match sim {
        Some(s) => {
            let c = s.clock.clone();
            Arc::new(move || c.now_ms())
        }
        None => {
            let origin = Instant::now();
            Arc::new(move || u64::try_from(origin.elapsed().as_millis()).unwrap_or(u64::MAX))
        }
    }
}

/// `--camera`: a real camera or a folder on its own thread, at `console.camera_fps`.
fn open_camera(
    spec: &str,
    config: &Config,
    clock: &Clock,
    app: &mut App,
) -> Result<CameraFeed, ConsoleError> {
    let failed = |source| ConsoleError::Camera {
        spec: spec.to_string(),
        source,
    };
    let period_ms = 1000 / u64::from(config.console.camera_fps.max(1));
    let source = crate::camera::open_spec(spec, &config.camera, period_ms).map_err(failed)?;
    app.log(
        super::log::Level::Info,
        format!("camera: {spec} (the sort engine's eyes)"),
    );
    CameraFeed::spawn(source, Duration::from_millis(period_ms), clock.clone()).map_err(failed)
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
            rig.camera(renderer, sim.render.clone(), fps).ok()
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
