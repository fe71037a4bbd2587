//! The effect interpreter: carries out what [`super::update::update`] asked for (the bus, the
//! soft stop, the simulator's clock, the config file, the sort thread, connecting) and feeds
//! what comes of it right away back through `update`.

use super::connect::connect;
use super::console::Console;
use super::event::{Effect, Event};
use super::log::wall_ms;
use super::recording::session_name;
use super::save_diff::save_diff;
use super::sort_thread::{SortInput, SortThread};
use super::update::update;
use crate::config::edit;
use crate::servo::{BusCommand, BusWorker, Gate};
use std::collections::VecDeque;

/// Carries out `effects` in order; the effects of an event that comes of one join the queue.
pub(super) fn apply(console: &mut Console, sort: &SortThread, effects: Vec<Effect>) {
    let mut effects: VecDeque<Effect> = effects.into();
    while let Some(effect) = effects.pop_front() {
        if let Some(event) = perform(console, sort, effect) {
            effects.extend(update(&mut console.app, event));
        }
    }
}

/// Does what `update` asked; what comes of it right away is another event.
fn perform(console: &mut Console, sort: &SortThread, effect: Effect) -> Option<Event> {
    let app = &mut console.app;
    match effect {
        // The sort keys, the recording and the registration go to the sort thread, which
        // idles without an engine (`update` asks only when there is one).
        Effect::Record(on) => {
            sort.send(SortInput::Record {
                on,
                config: Box::new(app.config.clone()),
                name: session_name(wall_ms()),
            });
            None
        }
        Effect::Register(q) => {
            sort.send(SortInput::Register(q));
            None
        }
        Effect::Retune => {
            let gate = Gate::from_config(&app.config);
            send_all(&console.worker, vec![BusCommand::SetGate(Box::new(gate))]);
            sort.send(SortInput::Retune(Box::new(app.config.clone())));
            None
        }
        Effect::Engine(key) => {
            sort.send(SortInput::Key(key));
            None
        }
        Effect::Bus(command) => {
            send_all(&console.worker, vec![command]);
            None
        }
        Effect::SoftStop => {
            if let Some(w) = &console.worker {
                w.stop();
            }
            None
        }
        Effect::SetTimeScale(scale) => {
            if let Some(s) = &console.sim {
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
        Effect::Calibrate(command) => {
            sort.send(SortInput::Calibrate(command));
            None
        }
        Effect::PrepareCalibrationSave(edits) => Some(Event::CalibrationDiff(
            super::save_diff::edits_diff(&app.config_path, &edits),
        )),
        // The same save as the offsets': validated, atomic, the old file kept as .bak.
        Effect::SaveCalibration(edits) => Some(Event::CalibrationSaved(
            edit::save(&app.config_path, &edits)
                .map(|backup| backup.display().to_string())
                .map_err(|e| e.to_string()),
        )),
        Effect::Connect => connect(console),
        Effect::Quit => None,
    }
}

/// Hands `commands` to the bus thread, when there is one.
pub(super) fn send_all(worker: &Option<BusWorker>, commands: Vec<BusCommand>) {
    if let Some(w) = worker {
        for c in commands {
            w.send(c);
        }
    }
}
