//! The console's helper threads that feed the event queue: keys (and resizes) from the
//! terminal, the operating system's signals, and panics of other threads turned into events.

use super::error::ConsoleError;
use super::event::{Event, Signal};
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

/// Turns every terminating signal ([`super::signals::TERMINATING`]) into an event: the loop
/// stops the arm at the next segment boundary, restores the terminal and quits. A second one
/// means the operator will not wait (the bus may be in a long wait it cannot cut short): the
/// terminal is restored here and the process ends at once, with the first signal's status.
pub fn spawn_signals(tx: Sender<Event>) -> Result<(), ConsoleError> {
    let mut signals = signal_hook::iterator::Signals::new(super::signals::TERMINATING)
        .map_err(ConsoleError::Signals)?;
    std::thread::Builder::new()
        .name("console-signals".into())
        .spawn(move || {
            for number in signals.forever() {
                if !super::signals::record(number) {
                    let first = super::signals::received().unwrap_or(number);
                    let _ = ratatui::try_restore();
                    std::process::exit(i32::from(super::signals::exit_status(first)));
                }
                // After the loop has ended nobody reads this: the next signal ends it.
                let _ = tx.send(Event::Signal(Signal::from_number(number)));
            }
        })
        .map(|_| ())
        .map_err(ConsoleError::Thread)
}
