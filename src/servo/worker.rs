//! The servo bus on its own thread, behind channels: commands in ([`BusCommand`]), events out
//! ([`BusEvent`]). The console's UI thread and the sort engine never wait on the firmware (a
//! 2.5 s segment blocks only this thread); a soft stop takes effect at the next segment
//! boundary.
//!
//! The soft stop is a latch kept here, at the motion edge: from [`BusWorker::stop`] until
//! [`BusWorker::release`] every move is held ([`BusEvent::Held`], nothing sent), whoever asked
//! for it — a jog, a named pose, a tuning re-move, the sort run.
//!
//! The worker plans every move itself, through the one gate, from the pose it knows at that
//! moment, so a plan is never stale. While a move runs, at most one next move waits (the newest
//! wins: a burst of jog presses becomes one move to the last target); other commands wait in
//! order until the move ends.

use super::bus_error::BusError;
use super::codec::{CHANNELS, ServoDeg};
use super::dialect::FirmwareId;
use super::driver::{BusSettings, Progress, ServoBus, StopHandle};
use super::gate::{Gate, Plan, Refusal, Target};
use super::transport::Transport;
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TryRecvError, unbounded};
use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often an idle bus looks for bytes nobody asked for (a reset banner while idle).
const IDLE_WATCH: Duration = Duration::from_millis(100);

/// Identifies a move in the events it causes.
pub type MoveId = u64;

#[derive(Debug, Clone)]
pub enum BusCommand {
    /// Move through the gate to `target`, planned from the pose the bus knows when it starts.
    Move { id: MoveId, target: Target },
    /// Soft stop: the current move ends at its next segment boundary and the latch holds every
    /// later move. Use [`BusWorker::stop`], which raises the latch and the running move's flag
    /// at once.
    Stop,
    /// Open the latch: moves asked for after this are planned and sent again. Use
    /// [`BusWorker::release`].
    Release,
    /// Leave the halted state after the operator has looked: drain, read the pose back.
    Resume,
    /// Read the angles (`GET`).
    Get,
    /// Close and open the port (the Uno resets; every servo jumps to 0°), then connect.
    Reconnect,
    /// Plan the moves from now on through this gate (the operator tuned an offset). A move
    /// in flight keeps the plan it started with.
    SetGate(Box<Gate>),
    /// End the thread (after the current segment).
    Shutdown,
}

/// A command as the log names it: short, never the gate's whole table.
impl std::fmt::Display for BusCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BusCommand::Move { id, .. } => write!(f, "move #{id}"),
            BusCommand::Stop => f.write_str("the stop"),
            BusCommand::Release => f.write_str("the release"),
            BusCommand::Resume => f.write_str("the resume"),
            BusCommand::Get => f.write_str("GET"),
            BusCommand::Reconnect => f.write_str("the reconnect"),
            BusCommand::SetGate(_) => f.write_str("the new offsets"),
            BusCommand::Shutdown => f.write_str("the shutdown"),
        }
    }
}

#[derive(Debug, Clone)]
pub enum BusEvent {
    /// Connect (or reconnect, or resume) synced the pose with `GET`.
    Connected {
        pose: ServoDeg,
        angles: [f64; CHANNELS],
        how: Synced,
    },
    /// The gate refused the move: nothing was sent.
    Refused { id: MoveId, refusal: Refusal },
    /// A move that waited was dropped before it started: a newer one replaced it, or a stop or
    /// a fault ended the move before it.
    Superseded { id: MoveId },
    /// The soft stop is latched: the move was not planned and nothing was sent.
    Held { id: MoveId },
    /// A move started; `plan` says what will be sent.
    MoveStarted { id: MoveId, plan: Plan },
    /// One segment is being written now (the firmware answers when it has moved).
    Sending {
        id: MoveId,
        index: usize,
        of: usize,
        line: String,
    },
    /// One segment is done and read back.
    Segment {
        id: MoveId,
        index: usize,
        of: usize,
        line: String,
        pose: ServoDeg,
        angles: [f64; CHANNELS],
    },
    /// The whole move is done.
    MoveDone { id: MoveId, pose: ServoDeg },
    /// A stop ended the move between segments; the arm stands at `pose`.
    Stopped { id: MoveId, pose: ServoDeg },
    /// `GET` answered.
    Angles {
        pose: ServoDeg,
        angles: [f64; CHANNELS],
    },
    /// Something failed. When `pose_known` is false the bus is halted: nothing more is sent
    /// until [`BusCommand::Resume`] or [`BusCommand::Reconnect`].
    Fault {
        id: Option<MoveId>,
        error: BusError,
        pose_known: bool,
    },
    /// Who answered `HELLO` on connect (after every [`BusEvent::Connected`] of a connect or
    /// reconnect, when `[firmware] protocol = "detect"`).
    Firmware { id: FirmwareId },
    /// On our firmware, how long a stop took from the request to the `STOPPED` reply, device
    /// ms (an upper bound); before the move's [`BusEvent::Stopped`].
    StopLatency { id: MoveId, ms: u64 },
    /// The thread ended.
    Closed,
}

/// How a [`BusEvent::Connected`] pose was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Synced {
    /// The port was opened (or reopened) and the board's boot banner came, then `GET`.
    Booted,
    /// The port was opened but no banner came (the board did not reset); read with `GET`.
    NoBanner,
    /// A halted bus was resumed: stale input drained, the pose read with `GET`; no boot.
    Resumed,
}

impl std::fmt::Display for Synced {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Synced::Booted => "boot banner seen",
            Synced::NoBanner => "no banner, read with GET",
            Synced::Resumed => "resumed, no reset: read back with GET",
        })
    }
}

/// The soft-stop latch, shared by the handle (which raises it at once) and the thread (which
/// opens it in command order, so a move sent before the release is still held).
#[derive(Debug, Clone, Default)]
struct Latch(Arc<AtomicBool>);

impl Latch {
    fn raise(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
    fn open(&self) {
        self.0.store(false, Ordering::SeqCst);
    }
    fn is_raised(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// The handle the UI thread holds.
pub struct BusWorker {
    commands: Sender<BusCommand>,
    events: Receiver<BusEvent>,
    stop: StopHandle,
    latch: Latch,
    thread: Option<JoinHandle<()>>,
}

impl BusWorker {
    /// Starts the thread: it connects over `transport` (waiting for the banner, then `GET`;
    /// nothing moves) and then serves commands.
    pub fn spawn<T: Transport + 'static>(
        transport: T,
        settings: BusSettings,
        gate: Gate,
    ) -> std::io::Result<BusWorker> {
        let (commands, command_rx) = unbounded();
        let (event_tx, events) = unbounded();
        let bus = ServoBus::new(transport, settings);
        let stop = bus.stop_handle();
        let latch = Latch::default();
        let worker_latch = latch.clone();
        let thread = std::thread::Builder::new()
            .name("servo-bus".into())
            .spawn(move || {
                let mut worker = Worker {
                    bus,
                    gate,
                    latch: worker_latch,
                    commands: command_rx,
                    events: event_tx,
                    next_move: None,
                    deferred: VecDeque::new(),
                    shutting_down: false,
                };
                worker.serve();
                let _ = worker.events.send(BusEvent::Closed);
            })?;
        Ok(BusWorker {
            commands,
            events,
            stop,
            latch,
            thread: Some(thread),
        })
    }

    /// Sends a command; false when the thread has ended.
    pub fn send(&self, command: BusCommand) -> bool {
        self.commands.send(command).is_ok()
    }

    /// Soft stop, at once: the running move ends at its next segment boundary and every move
    /// is held until [`BusWorker::release`].
    pub fn stop(&self) {
        self.latch.raise();
        self.stop.request_stop();
        let _ = self.commands.send(BusCommand::Stop);
    }

    /// Opens the soft-stop latch for the moves sent after this call. A move that the stop is
    /// ending still ends at its segment boundary.
    pub fn release(&self) -> bool {
        self.send(BusCommand::Release)
    }

    /// Whether the soft stop is latched (the release is applied in command order).
    pub fn latched(&self) -> bool {
        self.latch.is_raised()
    }

    /// The events, for `crossbeam_channel::select!`.
    pub fn events(&self) -> &Receiver<BusEvent> {
        &self.events
    }
}

impl BusWorker {
    /// Stops motion, asks the thread to end and waits at most `within` for it, returning the
    /// events it sent meanwhile (where the arm stopped). Past `within` the thread is left to
    /// end on its own: a connect waiting out the Uno's boot cannot be cut short, and the
    /// process may exit without it (the firmware finishes the `SET` it has either way).
    pub fn shutdown_within(mut self, within: Duration) -> Vec<BusEvent> {
        self.stop.request_stop();
        let _ = self.commands.send(BusCommand::Shutdown);
        let deadline = std::time::Instant::now() + within;
        let mut seen = Vec::new();
        loop {
            match self.events.recv_deadline(deadline) {
                Ok(BusEvent::Closed) | Err(_) => break,
                Ok(e) => seen.push(e),
            }
        }
        // Joined by Drop when it has ended; otherwise detached, not waited for.
        if self.thread.as_ref().is_some_and(|t| !t.is_finished()) {
            self.thread.take();
        }
        seen
    }
}

impl Drop for BusWorker {
    /// Stops motion at the next segment boundary and waits for the thread.
    fn drop(&mut self) {
        self.stop.request_stop();
        let _ = self.commands.send(BusCommand::Shutdown);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Worker<T: Transport> {
    bus: ServoBus<T>,
    gate: Gate,
    latch: Latch,
    commands: Receiver<BusCommand>,
    events: Sender<BusEvent>,
    /// The newest move asked for while another ran.
    next_move: Option<(MoveId, Target)>,
    /// Other commands that came while a move ran, in order.
    deferred: VecDeque<BusCommand>,
    shutting_down: bool,
}

impl<T: Transport> Worker<T> {
    fn serve(&mut self) {
        let connected = self.bus.connect();
        let how = self.connect_kind();
        let ok = connected.is_ok();
        self.report_sync(connected.map(|p| (p, how)));
        if ok {
            self.report_firmware();
        }
        while !self.shutting_down {
            let command = if let Some(c) = self.deferred.pop_front() {
                c
            } else if let Some((id, target)) = self.next_move.take() {
                BusCommand::Move { id, target }
            } else {
                match self.commands.recv_timeout(IDLE_WATCH) {
                    Ok(c) => c,
                    Err(RecvTimeoutError::Timeout) => {
                        self.watch_idle();
                        continue;
                    }
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            };
            self.handle(command);
        }
    }

    fn handle(&mut self, command: BusCommand) {
        match command {
            BusCommand::Move { id, target } => self.run_move(id, &target),
            // Idle: nothing to stop; the latch (raised by the handle) holds what comes.
            BusCommand::Stop => {}
            BusCommand::Release => self.release(),
            BusCommand::Resume => {
                let r = self.bus.resume();
                self.report_sync(r.map(|p| (p, Synced::Resumed)));
            }
            BusCommand::Reconnect => {
                let r = self.bus.reconnect();
                let how = self.connect_kind();
                let ok = r.is_ok();
                self.report_sync(r.map(|p| (p, how)));
                if ok {
                    self.report_firmware();
                }
            }
            BusCommand::Get => match self.bus.get() {
                Ok(angles) => {
                    if let Some(pose) = self.bus.pose() {
                        self.emit(BusEvent::Angles { pose, angles });
                    }
                }
                Err(e) => self.fault(None, e),
            },
            BusCommand::SetGate(gate) => self.gate = *gate,
            BusCommand::Shutdown => self.shutting_down = true,
        }
    }

    /// Opens the latch; the stop flag a finished move left behind goes with it, so the next
    /// move is not stopped before its first segment.
    fn release(&mut self) {
        self.latch.open();
        self.bus.stop_handle().take();
    }

    fn connect_kind(&self) -> Synced {
        if self.bus.banner_seen() {
            Synced::Booted
        } else {
            Synced::NoBanner
        }
    }

    fn run_move(&mut self, id: MoveId, target: &Target) {
        if self.latch.is_raised() {
            return self.emit(BusEvent::Held { id });
        }
        let plan = match self.gate.plan(target, self.bus.pose().as_ref()) {
            Ok(p) => p,
            Err(refusal) => {
                self.emit(BusEvent::Refused { id, refusal });
                return;
            }
        };
        let mut run = match self.bus.start_move(&plan) {
            Ok(r) => r,
            Err(e) => return self.fault(Some(id), e),
        };
        self.emit(BusEvent::MoveStarted {
            id,
            plan: plan.clone(),
        });
        loop {
            self.take_commands_during_move();
            let events = &self.events;
            let sending = |index: usize, of: usize, line: &str| {
                let _ = events.send(BusEvent::Sending {
                    id,
                    index,
                    of,
                    line: line.to_string(),
                });
            };
            match self.bus.step_with(&mut run, sending) {
                Ok(Progress::Segment {
                    index,
                    of,
                    pose,
                    angles,
                }) => {
                    let line = run.report().sent.last().cloned().unwrap_or_default();
                    self.emit(BusEvent::Segment {
                        id,
                        index,
                        of,
                        line,
                        pose,
                        angles,
                    });
                }
                Ok(Progress::Stopped) => {
                    // A stop also drops the move that was waiting: the operator said stop.
                    self.drop_next_move();
                    if let Some(ms) = run.report().stop_latency_ms {
                        self.emit(BusEvent::StopLatency { id, ms });
                    }
                    let pose = run.report().pose;
                    return self.emit(BusEvent::Stopped { id, pose });
                }
                Ok(Progress::Done) => {
                    // A stop that came during the last segment found nothing left to stop.
                    if !self.latch.is_raised() {
                        self.bus.stop_handle().take();
                    }
                    let pose = run.report().pose;
                    return self.emit(BusEvent::MoveDone { id, pose });
                }
                Err(e) => {
                    self.drop_next_move();
                    return self.fault(Some(id), e);
                }
            }
        }
    }

    fn drop_next_move(&mut self) {
        if let Some((id, _)) = self.next_move.take() {
            self.emit(BusEvent::Superseded { id });
        }
    }

    /// Between segments: note what arrived without waiting for anything.
    fn take_commands_during_move(&mut self) {
        loop {
            match self.commands.try_recv() {
                Ok(BusCommand::Move { id, .. }) if self.latch.is_raised() => {
                    self.emit(BusEvent::Held { id });
                }
                Ok(BusCommand::Move { id, target }) => {
                    if let Some((old, _)) = self.next_move.replace((id, target)) {
                        self.emit(BusEvent::Superseded { id: old });
                    }
                }
                // The flag the move checks is already raised by `BusWorker::stop`.
                Ok(BusCommand::Stop) => {}
                // In order: moves after the release go through; the move the stop is ending
                // still ends (its flag stays raised).
                Ok(BusCommand::Release) => self.latch.open(),
                Ok(BusCommand::Shutdown) => {
                    self.bus.request_stop();
                    self.shutting_down = true;
                }
                Ok(other) => {
                    tracing::debug!("{other} waits for the running move to end");
                    self.deferred.push_back(other);
                }
                Err(TryRecvError::Empty) => return,
                Err(TryRecvError::Disconnected) => {
                    self.bus.request_stop();
                    self.shutting_down = true;
                    return;
                }
            }
        }
    }

    /// An idle firmware says nothing; anything it prints is news (a `READY` is most likely the
    /// banner of a board that reset).
    fn watch_idle(&mut self) {
        if self.bus.pose().is_none() {
            return;
        }
        if let Err(e) = self.bus.check_idle() {
            self.fault(None, e);
        }
    }

    fn report_sync(&mut self, result: Result<(ServoDeg, Synced), BusError>) {
        match result {
            Ok((pose, how)) => {
                let angles = self
                    .bus
                    .last_angles()
                    .unwrap_or_else(|| pose.map(f64::from));
                self.emit(BusEvent::Connected { pose, angles, how });
            }
            Err(e) => self.fault(None, e),
        }
    }

    /// Only a bus that asked `HELLO` knows who answered; one that never asks says nothing (its
    /// events stay those of before our firmware).
    fn report_firmware(&mut self) {
        if self.bus.settings().protocol == crate::config::Protocol::Detect {
            let id = self.bus.firmware().clone();
            self.emit(BusEvent::Firmware { id });
        }
    }

    fn fault(&mut self, id: Option<MoveId>, error: BusError) {
        let pose_known = error.pose_known() && self.bus.pose().is_some();
        self.emit(BusEvent::Fault {
            id,
            error,
            pose_known,
        });
    }

    fn emit(&self, event: BusEvent) {
        // Nobody listening any more is not an error for the bus: it ends on Shutdown.
        let _ = self.events.send(event);
    }
}
