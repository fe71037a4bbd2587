//! One full console frame, drawn from a busy state into an off-screen buffer:
//! `cargo bench --bench tui`. The baseline in the same run is an empty frame (the terminal's
//! own diffing and buffer work), so the ratio is the panels' cost.

// The lint policy allows unwrap and expect only in test code, which criterion benches are not.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use visarm::config::Config;
use visarm::servo::BusEvent;
use visarm::tui::state::{App, BackendKind, TruthView};
use visarm::tui::theme::Theme;
use visarm::tui::{Event, ui, update};

fn busy_app() -> App {
    let config = Config::load(Path::new("config/visarm.toml")).expect("config");
    let mut app = App::new(
        config,
        PathBuf::from("config/visarm.toml"),
        BackendKind::Sim { time_scale: 1.0 },
        0,
    );
    update(
        &mut app,
        Event::Bus(BusEvent::Connected {
            pose: [0; 6],
            angles: [0.0; 6],
            how: visarm::servo::Synced::Booted,
        }),
    );
    let key = |c| Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE));
    for c in ['l', 'l', 'S'] {
        update(&mut app, key(c));
    }
    app.commanded_deg[..5].copy_from_slice(&app.config.poses.survey_deg.clone());
    update(&mut app, key('w'));
    for i in 0..200 {
        app.log(
            visarm::tui::log::Level::Info,
            format!("entry {i}: something the operator should read, long enough to wrap twice over in a narrow log panel"),
        );
    }
    app.truth = Some(TruthView {
        joints_deg: [1.0, 28.0, 77.0, 90.0, -10.0],
        tool_mm: [230.0, -20.0, 60.0],
        cubes: vec![("red".into(), [250.0, 0.0]), ("blue".into(), [280.0, 40.0])],
    });
    app
}

fn frame(c: &mut Criterion) {
    let app = busy_app();
    let theme = Theme { color: true };
    let mut group = c.benchmark_group("tui_frame");
    for (w, h) in [(80u16, 24u16), (160, 48)] {
        let mut terminal = Terminal::new(TestBackend::new(w, h)).expect("terminal");
        group.bench_function(format!("empty_{w}x{h}"), |b| {
            b.iter(|| {
                terminal
                    .draw(|f| {
                        black_box(f.area());
                    })
                    .map(|_| ())
            })
        });
        let mut terminal = Terminal::new(TestBackend::new(w, h)).expect("terminal");
        group.bench_function(format!("full_{w}x{h}"), |b| {
            b.iter(|| {
                terminal
                    .draw(|f| ui::render(f, black_box(&app), &theme))
                    .map(|_| ())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
