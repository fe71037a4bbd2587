//! Connecting a real arm when the operator says so: open the port (the Uno resets), clear its
//! hang-up-on-close flag and start a bus thread in place of the old one.

use super::console::Console;
use super::event::Event;
use super::options::BackendChoice;
use crate::config::Config;
use crate::record::RecordingTransport;
use crate::record::transcript::TranscriptSink;
use crate::servo::{BusSettings, BusWorker, Gate, SerialTransport};

/// Opens the real arm's port again (a dead link, or the first time); on the simulator nothing.
/// A port that cannot be opened comes back as an event.
pub(super) fn connect(console: &mut Console) -> Option<Event> {
    let BackendChoice::Serial { port, time_scale } = &console.backend else {
        return None;
    };
    match open_bus(port, *time_scale, &console.app.config, &console.transcript) {
        Ok(w) => {
            // A latched stop holds on the new link too.
            if console.app.stop_latched {
                w.stop();
            }
            // The old link's thread may still wait on a dead handle: let it end on its own
            // instead of joining it here.
            if let Some(old) = console.worker.replace(w) {
                let _ = std::thread::Builder::new()
                    .name("servo-bus-close".into())
                    .spawn(move || drop(old));
            }
            None
        }
        Err(e) => Some(Event::ConnectFailed(e)),
    }
}

fn open_bus(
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
