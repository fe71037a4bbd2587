//! The console's `tracing` subscriber: every event of every thread (the bus, the camera, the
//! vision, the sort run) becomes a log entry, sent into the loop's event queue like a key, so
//! it reaches the Log panel and the log file through `update` as the console's own lines do.
//! It writes nothing anywhere itself: nothing reaches stdout or stderr while the terminal is
//! the console's. Without a console (the one-shot commands) no subscriber is installed and
//! events go nowhere.

use super::event::Event;
use super::log::Level;
use crossbeam_channel::Sender;
use std::fmt::Write as _;
use tracing::field::{Field, Visit};
use tracing::{Metadata, Subscriber};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};

/// The crate's own prefix of an event's target (its module path), left out of the line.
const CRATE_PREFIX: &str = "visarm::";

/// Hands each event to the console as one log line.
pub struct ConsoleLayer {
    events: Sender<Event>,
}

impl ConsoleLayer {
    pub fn new(events: Sender<Event>) -> ConsoleLayer {
        ConsoleLayer { events }
    }
}

impl<S: Subscriber> Layer<S> for ConsoleLayer {
    fn enabled(&self, metadata: &Metadata<'_>, _: Context<'_, S>) -> bool {
        *metadata.level() <= tracing::Level::DEBUG
    }

    fn on_event(&self, event: &tracing::Event<'_>, _: Context<'_, S>) {
        let meta = event.metadata();
        let mut text = Text::default();
        event.record(&mut text);
        let line = line(meta.target(), &text);
        // The loop is gone (the console is closing): the line has nowhere to go.
        let _ = self
            .events
            .send(Event::Log(vec![(level(*meta.level()), line)]));
    }
}

/// Installs the console's subscriber for the whole process; false when one is there already
/// (a second console in one process keeps the first one's).
pub fn install(events: Sender<Event>) -> bool {
    let subscriber = tracing_subscriber::registry().with(ConsoleLayer::new(events));
    tracing::subscriber::set_global_default(subscriber).is_ok()
}

/// The console's level of a `tracing` level: debug is the segment-by-segment detail.
fn level(l: tracing::Level) -> Level {
    match l {
        tracing::Level::ERROR => Level::Error,
        tracing::Level::WARN => Level::Warn,
        tracing::Level::INFO => Level::Info,
        _ => Level::Detail,
    }
}

/// `camera::device: the message key=value`: where it came from, what it says.
fn line(target: &str, text: &Text) -> String {
    let target = target.strip_prefix(CRATE_PREFIX).unwrap_or(target);
    format!("{target}: {}{}", text.message, text.fields)
}

/// An event's message and its other fields, as text.
#[derive(Default)]
struct Text {
    message: String,
    fields: String,
}

impl Visit for Text {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            let _ = write!(self.fields, " {}={value}", field.name());
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            let _ = write!(self.fields, " {}={value:?}", field.name());
        }
    }
}

/// The log lines the console's layer makes of what `emit` traces (for tests of any module that
/// logs through `tracing`).
#[cfg(test)]
pub(crate) fn captured(emit: impl FnOnce()) -> Vec<(Level, String)> {
    let (tx, rx) = crossbeam_channel::unbounded();
    let subscriber = tracing_subscriber::registry().with(ConsoleLayer::new(tx));
    tracing::subscriber::with_default(subscriber, emit);
    rx.try_iter()
        .flat_map(|e| match e {
            Event::Log(lines) => lines,
            other => panic!("{other:?}"),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_of_any_thread_becomes_one_log_line_for_the_loop() {
        let lines = captured(|| {
            tracing::warn!(frames = 3, "the camera dropped");
            tracing::debug!("a segment");
            tracing::trace!("too fine for the console");
        });
        assert_eq!(
            lines,
            [
                (
                    Level::Warn,
                    "tui::log_layer::tests: the camera dropped frames=3".to_string()
                ),
                (
                    Level::Detail,
                    "tui::log_layer::tests: a segment".to_string()
                ),
            ]
        );
    }
}
