//! How long a key waits for the screen while the vision pipeline looks at a frame:
//! `cargo bench --bench key_latency`. Both cases start the look and, at the same moment, a key
//! arrives; the time measured is from the key to the end of the redraw that shows it.
//!
//! - `inline` (the loop before the sort thread, the baseline): the UI thread runs the look
//!   (registration and colour detection on a 640x480 survey frame), then the key, then draws.
//! - `sort_thread` (now): the frame goes to the sort thread, which looks on its own core; the
//!   UI thread handles the key and draws at once.
//!
//! The ratio inline / sort_thread is the figure; absolute times depend on the machine.

// The lint policy allows unwrap and expect only in test code, which criterion benches are not.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use criterion::{Criterion, criterion_group, criterion_main};
use crossbeam_channel::unbounded;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicU64;
use std::time::{Duration, Instant};
use visarm::camera::Frame;
use visarm::config::Config;
use visarm::servo::{BusEvent, Synced};
use visarm::sim::arm_model::{ArmModel, ArmPhysics, servo_command_deg};
use visarm::sim::render::Renderer;
use visarm::sim::world::World;
use visarm::tui::live_detect::LiveDetector;
use visarm::tui::sort_thread::{SortInput, SortNews, SortSetup, SortThread};
use visarm::tui::state::{App, BackendKind};
use visarm::tui::theme::Theme;
use visarm::tui::{Event, ui, update};

/// Survey frames of two scenes (a look at each gives a different view, so the sort thread
/// tells every one).
fn survey_frames(config: &Config) -> [Frame; 2] {
    let sim = config.sim.as_ref().expect("[sim]");
    let renderer = Renderer::new(config).expect("renderer");
    let options = sim.render.clone();
    [3u64, 4].map(|seed| {
        let world = World::generate(config, sim, 6, seed).expect("scene");
        let servo = servo_command_deg(config, &config.poses.survey_deg, config.gripper.open_deg);
        let mut arm = ArmPhysics::new(ArmModel::from_config(config, sim), servo, seed);
        let state = arm.settle(servo, false);
        renderer.render(&world, &state, &options, seed)
    })
}

fn survey_servo(config: &Config) -> [i32; 6] {
    let servo = servo_command_deg(config, &config.poses.survey_deg, config.gripper.open_deg);
    servo.map(|s| s.round() as i32)
}

fn app(config: &Config) -> App {
    let mut app = App::new(
        config.clone(),
        PathBuf::from("config/visarm.toml"),
        BackendKind::Sim { time_scale: 1.0 },
        0,
    );
    update(
        &mut app,
        Event::Bus(BusEvent::Connected {
            pose: survey_servo(config),
            angles: survey_servo(config).map(f64::from),
            how: Synced::Booted,
        }),
    );
    app
}

fn key_and_draw(app: &mut App, terminal: &mut Terminal<TestBackend>, theme: &Theme) {
    let key = Event::Key(KeyEvent::new(KeyCode::Char('2'), KeyModifiers::NONE));
    update(app, key);
    terminal.draw(|f| ui::render(f, app, theme)).expect("draw");
}

fn latency(c: &mut Criterion) {
    let config = Config::load(Path::new("config/visarm.toml")).expect("config");
    let frames = survey_frames(&config);
    let theme = Theme { color: true };
    let standing = BusEvent::Connected {
        pose: survey_servo(&config),
        angles: survey_servo(&config).map(f64::from),
        how: Synced::Booted,
    };
    let mut group = c.benchmark_group("key_during_a_look");
    group.sample_size(20);

    let mut app_inline = app(&config);
    let mut terminal = Terminal::new(TestBackend::new(80, 24)).expect("terminal");
    let mut live = LiveDetector::new(&config).expect("vision").expect("on");
    live.on_bus(&standing, 0);
    let mut stamp = 0u64;
    group.bench_function("inline", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                stamp += 1000;
                // Alternate scenes across calls too: the thread tells a view only when it changed.
                let mut frame = frames[(stamp / 1000 % 2) as usize].clone();
                frame.timestamp_ms = stamp;
                let key_at = Instant::now();
                let looked = live.on_frame(&frame);
                assert!(matches!(looked, Some(Ok(_))), "the look ran");
                key_and_draw(&mut app_inline, &mut terminal, &theme);
                total += key_at.elapsed();
            }
            total
        })
    });

    let mut app_threaded = app(&config);
    let mut terminal = Terminal::new(TestBackend::new(80, 24)).expect("terminal");
    let (frame_tx, frame_rx) = unbounded();
    let thread = SortThread::spawn(
        None,
        SortSetup {
            frames: frame_rx,
            demand: None,
            tick_ms: 200,
            frame_count: Arc::new(AtomicU64::new(0)),
            transcript: Arc::new(std::sync::Mutex::new(None)),
            recordings: std::env::temp_dir(),
            live: LiveDetector::new(&config).expect("vision"),
            clock: Arc::new(|| 0),
            gauge: visarm::tui::gauge::GaugeWatch::new(&config),
        },
    )
    .expect("sort thread");
    thread.send(SortInput::Bus(standing.clone()));
    let mut stamp = 0u64;
    group.bench_function("sort_thread", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                stamp += 1000;
                // Alternate scenes across calls too: the thread tells a view only when it changed.
                let mut frame = frames[(stamp / 1000 % 2) as usize].clone();
                frame.timestamp_ms = stamp;
                let key_at = Instant::now();
                frame_tx.send(frame).expect("sort thread");
                key_and_draw(&mut app_threaded, &mut terminal, &theme);
                total += key_at.elapsed();
                // Not timed: the look ends before the next key, as in the inline case.
                loop {
                    match thread.news().recv_timeout(Duration::from_secs(10)) {
                        Ok(SortNews::Live(r)) => {
                            assert!(r.is_ok(), "the look ran: {r:?}");
                            break;
                        }
                        Ok(_) => {}
                        Err(e) => panic!("no look from the sort thread: {e}"),
                    }
                }
            }
            total
        })
    });
    group.finish();
}

criterion_group!(benches, latency);
criterion_main!(benches);
