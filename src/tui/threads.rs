//! The console's helper threads that feed the event queue: keys (and resizes) from the
//! terminal, the operating system's signals, and panics of other threads turned into events.

use super::event::{Event, Signal};
use super::run::ConsoleError;
use crossbeam_channel::Sender;
use ratatui::crossterm::event as term_event;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How long the input thread waits for a key before it looks at its stop flag.
const INPUT_POLL: Duration = Duration::from_millis(100);

/// A panic on the main thread restores the terminal first (ratatui's hook, kept as the
/// fallback); one on any other thread must not: the main thread still owns the screen. It
/// becomes an event instead, and the loop stops the arm and quits (or, for the camera, goes on
/// without it).
pub fn route_panics(events: Sender<Event>) {
    let main = std::thread::current().id();
    let restore_and_print = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let current = std::thread::current();
        if current.id() == main {
            restore_and_print(info);
            return;
        }
        let thread = current.name().unwrap_or("unnamed").to_string();
        let message = info.to_string().replace('\n', " ");
        if events.send(Event::Panicked { thread, message }).is_err() {
            restore_and_print(info);
        }
    }));
}

pub fn spawn_input(tx: Sender<Event>, stop: Arc<AtomicBool>) -> Result<(), ConsoleError> {
    std::thread::Builder::new()
        .name("console-keys".into())
        .spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                match term_event::poll(INPUT_POLL) {
                    Ok(false) => {}
                    Ok(true) => {
                        let event = match term_event::read() {
                            Ok(term_event::Event::Key(k)) => Event::Key(k),
                            Ok(term_event::Event::Resize(..)) => Event::Resize,
                            Ok(_) => continue,
                            Err(_) => return,
                        };
                        if tx.send(event).is_err() {
                            return;
                        }
                    }
                    // The terminal is gone (SSH dropped): the signal thread reports it.
                    Err(_) => return,
                }
            }
        })
        .map(|_| ())
        .map_err(ConsoleError::Thread)
}

pub fn spawn_signals(tx: Sender<Event>) -> Result<(), ConsoleError> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGHUP, SIGTERM, SIGINT])
        .map_err(ConsoleError::Signals)?;
    std::thread::Builder::new()
        .name("console-signals".into())
        .spawn(move || {
            for s in signals.forever() {
                let signal = match s {
                    SIGHUP => Signal::HangUp,
                    SIGTERM => Signal::Terminate,
                    _ => Signal::Interrupt,
                };
                if tx.send(Event::Signal(signal)).is_err() {
                    return;
                }
            }
        })
        .map(|_| ())
        .map_err(ConsoleError::Thread)
}
