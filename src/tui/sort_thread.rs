//! The sort run, its vision and the session recording on a thread of their own, beside the
//! bus thread: registration, colour detection and PNG encoding never hold up the UI thread
//! (a look costs tens of ms of OpenCV; a recorded frame its PNG). The loop forwards bus events,
//! the operator's sort keys and config changes; the thread takes the camera's frames itself and
//! answers with [`SortNews`] into the loop's `select!` (gitui's `AsyncSingleJob` pattern), so
//! that the console's state changes only in `update`. The run's log lines go through `tracing`
//! (target `sort`), as the bus, camera and vision threads' do.

use super::action::SortKey;
use super::calibration::{CalibrateCommand, CalibrationDone, CalibrationView};
use super::calibration_run::CalibrationRun;
use super::console_run::{ConsoleRun, Steps};
use super::engine::EngineView;
use super::gauge::{GaugeShown, GaugeWatch};
use super::live_detect::{LiveDetections, LiveDetector};
use super::log::Level;
use super::recording::ConsoleRecording;
use crate::camera::Frame;
use crate::camera::demand::FrameDemand;
use crate::config::Config;
use crate::record::transcript::TranscriptSink;
use crate::servo::{BusCommand, BusEvent};
use crossbeam_channel::{Receiver, Sender, after, never, select, tick, unbounded};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// What the loop tells the sort thread.
#[derive(Debug)]
pub enum SortInput {
    /// Every bus event (the run's own moves, a halt, a resumed bus).
    Bus(BusEvent),
    Key(SortKey),
    /// Register the empty board from the next frame, taken at these joints.
    Register([f64; 5]),
    /// The operator tuned the offsets: the planner uses these from now on.
    Retune(Box<Config>),
    /// The arm's calibration: start one, or a step, run, pause or abort of it.
    Calibrate(CalibrateCommand),
    /// Start a session recording named `name` (with the config in force), or stop it.
    Record {
        on: bool,
        config: Box<Config>,
        name: String,
    },
    Shutdown,
}

/// What the sort thread tells the loop.
#[derive(Debug)]
pub enum SortNews {
    /// Moves of the run, for the bus thread.
    Bus(Vec<BusCommand>),
    /// The engine's view changed.
    View(EngineView),
    /// A recording started or stopped (`Ok`: its directory) or failed.
    Recording {
        on: bool,
        result: Result<String, String>,
    },
    /// What the camera sees now, while no run looks (or why it could not tell).
    Live(Result<LiveDetections, String>),
    /// A registration from a frame held against the model (the tuning gauge).
    Gauge(GaugeShown),
    /// The calibration's panel changed.
    Calibration(CalibrationView),
    /// The calibration finished: its report and what a write would change.
    Calibrated(Box<CalibrationDone>),
}

/// The handle the loop holds; dropping it ends the thread (a recording is closed first).
pub struct SortThread {
    inputs: Sender<SortInput>,
    news: Receiver<SortNews>,
    thread: Option<JoinHandle<()>>,
}

/// What the thread needs besides the run itself.
pub struct SortSetup {
    /// The camera's frames (never, without a camera).
    pub frames: Receiver<Frame>,
    /// Asks the camera for a frame now, while a look waits (its period is the console's
    /// camera rate, a couple of frames a second).
    pub demand: Option<FrameDemand>,
    /// The run's clock ticks (waits end on them), ms.
    pub tick_ms: u64,
    /// Counts the frames that arrived, for the camera rate the status line shows.
    pub frame_count: Arc<AtomicU64>,
    /// The serial transcript a recording drains.
    pub transcript: TranscriptSink,
    /// Where recordings go.
    pub recordings: PathBuf,
    /// Live detections between the run's looks (`console.live_detect_hz` 0: none).
    pub live: Option<LiveDetector>,
    /// The rig's clock (frames are stamped on it).
    pub clock: crate::camera::feed::Clock,
    /// The tuning gauge: every registration from a frame against the model.
    pub gauge: GaugeWatch,
}

impl SortThread {
    /// Starts the thread with `link` (no sort engine: `None`; recordings still take the serial
    /// transcript).
    pub fn spawn(link: Option<ConsoleRun>, setup: SortSetup) -> std::io::Result<SortThread> {
        let (inputs, input_rx) = unbounded();
        let (news_tx, news) = unbounded();
        let thread = std::thread::Builder::new()
            .name("sort-run".into())
            .spawn(move || {
                let mut worker = Worker {
                    link,
                    setup,
                    news: news_tx,
                    recording: None,
                    shown: None,
                    calibration: None,
                };
                worker.serve(&input_rx);
            })?;
        Ok(SortThread {
            inputs,
            news,
            thread: Some(thread),
        })
    }

    /// False when the thread has ended.
    pub fn send(&self, input: SortInput) -> bool {
        self.inputs.send(input).is_ok()
    }

    /// The news, for `crossbeam_channel::select!`.
    pub fn news(&self) -> &Receiver<SortNews> {
        &self.news
    }
}

impl Drop for SortThread {
    fn drop(&mut self) {
        let _ = self.inputs.send(SortInput::Shutdown);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// How often the clock is read while a pause runs, wall time.
const PAUSE_POLL: Duration = Duration::from_millis(5);

struct Worker {
    link: Option<ConsoleRun>,
    setup: SortSetup,
    news: Sender<SortNews>,
    recording: Option<ConsoleRecording>,
    /// The live detections last told (news only when they change).
    shown: Option<LiveDetections>,
    /// The arm's calibration, while one is under way (it owns the bus then).
    calibration: Option<CalibrationRun>,
}

/// Live detections that would look the same on screen: same cubes within a pixel and a
/// millimetre, the same pose source.
fn same_view(a: &LiveDetections, b: &LiveDetections) -> bool {
    let close = |x: f64, y: f64, tol: f64| (x - y).abs() < tol;
    a.pose_source == b.pose_source
        && a.pose_from_frame == b.pose_from_frame
        && a.rows.len() == b.rows.len()
        && a.rows.iter().zip(&b.rows).all(|(r, s)| {
            r.color == s.color
                && close(r.pixel[0], s.pixel[0], 1.0)
                && close(r.pixel[1], s.pixel[1], 1.0)
                && match (r.robot_mm, s.robot_mm) {
                    (Some(p), Some(q)) => p.iter().zip(&q).all(|(u, v)| close(*u, *v, 1.0)),
                    (None, None) => true,
                    _ => false,
                }
        })
}

/// The run's log line as a `tracing` event of target `sort`: the console's subscriber
/// (`log_layer`) shows it in the Log panel and the file as `sort: <line>`, like every thread's.
fn trace(level: Level, line: &str) {
    match level {
        Level::Error => tracing::error!(target: "sort", "{line}"),
        Level::Warn => tracing::warn!(target: "sort", "{line}"),
        Level::Info => tracing::info!(target: "sort", "{line}"),
        Level::Detail => tracing::debug!(target: "sort", "{line}"),
    }
}

/// The calibration's log line as a `tracing` event of target `calibrate`.
fn trace_calibration(level: Level, line: &str) {
    match level {
        Level::Error => tracing::error!(target: "calibrate", "{line}"),
        Level::Warn => tracing::warn!(target: "calibrate", "{line}"),
        Level::Info => tracing::info!(target: "calibrate", "{line}"),
        Level::Detail => tracing::debug!(target: "calibrate", "{line}"),
    }
}

impl Worker {
    fn serve(&mut self, inputs: &Receiver<SortInput>) {
        let ticker = tick(Duration::from_millis(self.setup.tick_ms.max(1)));
        let frames = self.setup.frames.clone();
        if let Some(view) = self.link.as_mut().and_then(ConsoleRun::view) {
            self.tell(SortNews::View(view));
        }
        loop {
            // A pause (a settle) ends on the clock: read it often then, not at the next tick,
            // which is 200 ms of wall time and far more of a fast simulator's.
            let pause_end = if self.pausing() {
                after(PAUSE_POLL)
            } else {
                never()
            };
            select! {
                recv(inputs) -> input => match input {
                    Ok(SortInput::Shutdown) | Err(_) => break,
                    Ok(input) => self.handle(input),
                },
                recv(frames) -> frame => if let Ok(frame) = frame {
                    self.setup.frame_count.fetch_add(1, Ordering::Relaxed);
                    // What the loop said before this frame came counts first (the arm came
                    // to rest, a key): select! picks among ready channels at random.
                    while let Ok(input) = inputs.try_recv() {
                        if let SortInput::Shutdown = input {
                            return self.close();
                        }
                        self.handle(input);
                    }
                    self.on_frame(&frame);
                },
                recv(ticker) -> _ => self.on_tick(),
                recv(pause_end) -> _ => self.on_tick(),
            }
            self.report();
            self.ask_for_a_frame();
        }
        self.close();
    }

    /// The clock moved on: a pause that is over ends.
    fn on_tick(&mut self) {
        if let Some(c) = self.calibration.as_mut() {
            let commands = c.tick();
            self.bus(commands);
        }
        if let Some(link) = self.link.as_mut() {
            let commands = link.tick();
            self.bus(commands);
        }
    }

    /// Whether the calibration or the run pauses for a time of its own.
    fn pausing(&self) -> bool {
        self.calibration
            .as_ref()
            .is_some_and(CalibrationRun::waiting)
            || self.link.as_ref().is_some_and(ConsoleRun::waiting)
    }

    /// A look that waits gets its frame now, not at the camera's next period.
    fn ask_for_a_frame(&self) {
        let calibrating = self
            .calibration
            .as_ref()
            .is_some_and(CalibrationRun::looking);
        let running = self.link.as_ref().is_some_and(ConsoleRun::looking);
        if let (true, Some(demand)) = (calibrating || running, &self.setup.demand) {
            demand.ask();
        }
    }

    /// The thread ends: a recording writes the rest first.
    fn close(&mut self) {
        if self.recording.is_some() {
            self.record_off();
        }
    }

    /// The run's look takes the frame when it waits for one; otherwise live detection may.
    fn on_frame(&mut self, frame: &Frame) {
        // A calibration's look has the frame (and the CPU) to itself.
        if let Some(c) = self.calibration.as_mut()
            && c.looking()
        {
            let commands = c.on_frame(frame);
            return self.bus(commands);
        }
        let looking = self.link.as_ref().is_some_and(ConsoleRun::looking);
        if let Some(link) = self.link.as_mut() {
            let commands = link.on_frame(frame);
            if let Some(pose) = link.take_board_pose() {
                self.gauge(&pose, "look", frame.timestamp_ms);
            }
            self.bus(commands);
        }
        if looking {
            return;
        }
        let Some(live) = self.setup.live.as_mut() else {
            return;
        };
        let seen = live.on_frame(frame);
        if let Some(pose) = live.take_board_pose() {
            self.gauge(&pose, "live", frame.timestamp_ms);
        }
        match seen {
            Some(Ok(view)) if !self.shown.as_ref().is_some_and(|s| same_view(s, &view)) => {
                self.shown = Some(view.clone());
                self.tell(SortNews::Live(Ok(view)));
            }
            Some(Err(e)) => self.tell(SortNews::Live(Err(e.to_string()))),
            Some(Ok(_)) | None => {}
        }
    }

    /// A registration from a frame, against the model (when the arm stood for it).
    fn gauge(&self, pose: &crate::vision::geometry::BoardPose, source: &'static str, ms: u64) {
        if let Some(shown) = self.setup.gauge.read(pose, source, ms) {
            self.tell(SortNews::Gauge(shown));
        }
    }

    fn handle(&mut self, input: SortInput) {
        match input {
            SortInput::Bus(event) => {
                self.setup.gauge.on_bus(&event);
                if let Some(live) = self.setup.live.as_mut() {
                    live.on_bus(&event, (self.setup.clock)());
                }
                if let Some(c) = self.calibration.as_mut() {
                    let commands = c.on_bus(&event);
                    self.bus(commands);
                }
                if let Some(link) = self.link.as_mut() {
                    let commands = link.on_bus(&event);
                    self.bus(commands);
                }
            }
            SortInput::Key(key) => {
                if let Some(link) = self.link.as_mut() {
                    let commands = link.command(key);
                    self.bus(commands);
                }
            }
            SortInput::Register(q) => {
                if let Some(link) = self.link.as_mut() {
                    link.request_register(q);
                }
            }
            SortInput::Retune(config) => {
                self.setup.gauge.retune(&config);
                if let Some(live) = self.setup.live.as_mut() {
                    live.retune(&config);
                }
                if let Some(link) = self.link.as_mut() {
                    link.retune(&config);
                }
            }
            SortInput::Calibrate(command) => self.calibrate(command),
            SortInput::Record {
                on: true,
                config,
                name,
            } => self.record_on(&config, &name),
            SortInput::Record { on: false, .. } => self.record_off(),
            SortInput::Shutdown => {}
        }
    }

    fn calibrate(&mut self, command: CalibrateCommand) {
        match command {
            CalibrateCommand::Start { config, pose } => {
                if self
                    .calibration
                    .as_ref()
                    .is_some_and(CalibrationRun::active)
                {
                    return trace_calibration(Level::Warn, "a calibration is already under way");
                }
                match CalibrationRun::new(&config, pose.as_ref(), self.setup.clock.clone()) {
                    Ok(run) => self.calibration = Some(run),
                    Err(e) => trace_calibration(Level::Error, &format!("cannot start: {e}")),
                }
            }
            CalibrateCommand::Key(key) => {
                if let Some(c) = self.calibration.as_mut() {
                    let commands = c.command(key);
                    self.bus(commands);
                }
            }
        }
    }

    fn bus(&self, commands: Vec<BusCommand>) {
        if !commands.is_empty() {
            self.tell(SortNews::Bus(commands));
        }
    }

    /// The engine's log and view when they changed; what a recording takes.
    fn report(&mut self) {
        if let Some(c) = self.calibration.as_mut() {
            for (level, line) in c.take_log() {
                trace_calibration(level, &line);
            }
            let view = c.view();
            let done = c.take_done();
            if let Some(view) = view {
                self.tell(SortNews::Calibration(view));
            }
            if let Some(done) = done {
                self.tell(SortNews::Calibrated(Box::new(done)));
            }
        }
        let Some(link) = self.link.as_mut() else {
            self.collect(Steps::none());
            return;
        };
        for (level, line) in link.take_log() {
            trace(level, &line);
        }
        let view = link.view();
        // Taken every time, so that nothing piles up while nobody records.
        let steps = link.take_record();
        if let Some(view) = view {
            self.tell(SortNews::View(view));
        }
        self.collect(steps);
    }

    fn collect(&mut self, steps: Steps) {
        if let Some(r) = self.recording.as_mut()
            && let Err(e) = r.collect(steps)
        {
            self.recording = None;
            self.tell(SortNews::Recording {
                on: false,
                result: Err(format!("stopped: {e}")),
            });
        }
    }

    fn record_on(&mut self, config: &Config, name: &str) {
        if self.recording.is_some() {
            return self.tell(SortNews::Recording {
                on: true,
                result: Err("a recording is already running".into()),
            });
        }
        // What the run did before the recording started is not part of it.
        if let Some(link) = self.link.as_mut() {
            let _ = link.take_record();
        }
        let result = ConsoleRecording::start(
            &self.setup.recordings,
            config,
            self.setup.transcript.clone(),
            name,
        )
        .map(|r| {
            let dir = r.dir().display().to_string();
            self.recording = Some(r);
            dir
        })
        .map_err(|e| e.to_string());
        self.tell(SortNews::Recording { on: true, result });
    }

    fn record_off(&mut self) {
        let result = match self.recording.take() {
            Some(r) => {
                let last = self
                    .link
                    .as_mut()
                    .map_or_else(Steps::none, ConsoleRun::take_record);
                r.stop(last)
                    .map(|d| d.display().to_string())
                    .map_err(|e| e.to_string())
            }
            None => Err("no recording is running".into()),
        };
        self.tell(SortNews::Recording { on: false, result });
    }

    fn tell(&self, news: SortNews) {
        // The loop has gone: nothing to tell; the thread ends on Shutdown.
        let _ = self.news.send(news);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::log_layer::captured;

    #[test]
    fn the_run_s_lines_reach_the_log_panel_as_sort_lines_at_their_level() {
        let lines = captured(|| {
            trace(Level::Warn, "cube #2 skipped: out of reach");
            trace(Level::Error, "fault: the bus halted");
            trace(Level::Info, "board registered (checkerboard): 45 corners");
        });
        assert_eq!(
            lines,
            [
                (Level::Warn, "sort: cube #2 skipped: out of reach".into()),
                (Level::Error, "sort: fault: the bus halted".into()),
                (
                    Level::Info,
                    "sort: board registered (checkerboard): 45 corners".into()
                ),
            ]
        );
    }
}
