//! The console's loop: the main thread owns the terminal and the state; keys, signals, the
//! servo bus, the sort thread, the simulator's truth and the camera arrive over channels into
//! one `select!`. It never waits on the bus: a 2.5 s segment runs on the bus thread while keys
//! keep coming. It redraws only after a change, at most `console.max_fps` times a second.

use super::console::Console;
use super::console_run::ConsoleRun;
use super::effects::{apply, send_all};
use super::error::ConsoleError;
use super::event::Event;
use super::live_detect::LiveDetector;
use super::log::{Level, wall_ms};
use super::sort_thread::{SortInput, SortNews, SortSetup, SortThread};
use super::state::App;
use super::theme::Theme;
use super::ui;
use super::update::update;
use super::watch::{CameraRate, TruthAverage, camera_rate, on_tick};
use crate::camera::Frame as CameraFrame;
use crate::config::Config;
use crate::servo::{BusCommand, BusEvent};
use crossbeam_channel::{Receiver, never, select, tick};
use ratatui::crossterm::terminal::{BeginSynchronizedUpdate, EndSynchronizedUpdate};
use ratatui::crossterm::{execute, queue};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Recordings go under `./recordings/` (a checkout's own folder when run from it).
const RECORDINGS_DIR: &str = "recordings";

/// How long quitting waits for a recording to write its last files, wall time.
const RECORDING_CLOSE_WAIT: Duration = Duration::from_secs(5);

/// Runs until the operator quits, a signal arrives or the event queue closes.
pub(super) fn run(
    console: &mut Console,
    terminal: &mut ratatui::DefaultTerminal,
    events: &Receiver<Event>,
) -> Result<(), ConsoleError> {
    let frame_gap = Duration::from_millis(1000 / u64::from(console.config.console.max_fps.max(1)));
    let ticker = tick(Duration::from_millis(console.config.console.tick_ms));
    let chain = console.app.arm.chain.clone();
    let has_camera =
        console.feed.is_some() || console.sim.as_ref().is_some_and(|s| s.camera.is_some());
    let frame_count = Arc::new(AtomicU64::new(0));
    let sort = start_sort(console, has_camera, &frame_count)?;
    let no_end = never::<crate::camera::CameraError>();
    let ended = console.feed.as_ref().map(|f| f.ended().clone());
    let mut camera_end = ended.as_ref().unwrap_or(&no_end);
    let mut rate = CameraRate::default();
    let mut average = TruthAverage::default();
    let mut dirty = true;
    let mut last_draw: Option<Instant> = None;
    loop {
        let due = last_draw.map_or(Duration::ZERO, |t| frame_gap.saturating_sub(t.elapsed()));
        if dirty && due.is_zero() {
            draw(terminal, &console.app, &console.theme)?;
            dirty = false;
            last_draw = Some(Instant::now());
        }
        let no_bus = never::<BusEvent>();
        let bus = console.worker.as_ref().map_or(&no_bus, |w| w.events());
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
                    send_all(&console.worker, commands);
                    None
                }
                // A recording starts with the pose read back, so that its transcript can be
                // told again from where the arm stood.
                Ok(news @ SortNews::Recording { on: true, result: Ok(_) }) => {
                    send_all(&console.worker, vec![BusCommand::Get]);
                    news_event(news)
                }
                Ok(news) => news_event(news),
                Err(_) => None,
            },
            recv(camera_end) -> e => {
                camera_end = &no_end;
                e.ok().map(|e| Event::CameraEnded(e.to_string()))
            }
            recv(ticker) -> _ => {
                rate.frames += u32::try_from(frame_count.swap(0, Ordering::Relaxed)).unwrap_or(u32::MAX);
                camera_rate(has_camera, &mut rate).or_else(|| {
                    let truth = console.sim.as_ref().map(|s| &s.truth);
                    on_tick(&console.app, truth, &chain, &mut average)
                })
            }
            default(wait) => None,
        };
        let Some(event) = event else {
            continue;
        };
        console.app.now_ms = wall_ms();
        let effects = update(&mut console.app, event);
        dirty = true;
        apply(console, &sort, effects);
        console.log_file.sync(&console.app);
        if console.app.quit {
            if console.app.recording {
                close_recording(&mut console.app, &sort);
                console.log_file.sync(&console.app);
            }
            return Ok(());
        }
    }
}

/// The sort thread, with the engine wherever there is a camera to be its eyes.
fn start_sort(
    console: &mut Console,
    has_camera: bool,
    frame_count: &Arc<AtomicU64>,
) -> Result<SortThread, ConsoleError> {
    let config = &console.config;
    let app = &mut console.app;
    let no_frames = never::<CameraFrame>();
    let (frames, demand) = match (
        &console.feed,
        console.sim.as_ref().and_then(|s| s.camera.as_ref()),
    ) {
        (Some(feed), _) => (feed.frames(), Some(feed.demand())),
        (None, Some(camera)) => (camera.frames(), Some(camera.demand())),
        (None, None) => (&no_frames, None),
    };
    let link = if has_camera {
        match ConsoleRun::new(config, console.clock.clone()) {
            Ok(link) => Some(link),
            Err(e) => {
                app.log(Level::Warn, format!("sort engine unavailable: {e}"));
                None
            }
        }
    } else {
        None
    };
    SortThread::spawn(
        link,
        SortSetup {
            frames: frames.clone(),
            demand,
            tick_ms: config.console.tick_ms,
            frame_count: frame_count.clone(),
            transcript: console.transcript.clone(),
            recordings: PathBuf::from(RECORDINGS_DIR),
            live: live_detector(app, config, has_camera),
            clock: console.clock.clone(),
            gauge: super::gauge::GaugeWatch::new(config),
        },
    )
    .map_err(ConsoleError::Thread)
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
            if let Some(event) = news_event(news) {
                update(app, event);
            }
            return;
        }
    }
    app.log(
        Level::Warn,
        "the recording did not close in time: its last steps may be missing",
    );
}

/// The sort thread's news as a console event; bus commands are none (they go to the bus).
fn news_event(news: SortNews) -> Option<Event> {
    match news {
        SortNews::View(view) => Some(Event::Engine(view)),
        SortNews::Recording { on, result } => Some(Event::Recording { on, result }),
        SortNews::Live(live) => Some(Event::Live(live)),
        SortNews::Gauge(shown) => Some(Event::Gauge(shown)),
        SortNews::Calibration(view) => Some(Event::Calibration(view)),
        SortNews::Calibrated(done) => Some(Event::Calibrated(done)),
        SortNews::Bus(_) => None,
    }
}

/// One frame of the screen, in a synchronized update (no half-drawn screens over SSH).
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
