//! A recorded session told again: today's engine decides, today's vision looks at the
//! recorded frames, today's driver talks to the recorded serial replies ([`ReplayLink`]). Its
//! actions are checked against `events.jsonl` and its serial lines against
//! `transcript.jsonl`; the first place it leaves the recording is reported.

use super::format::{EventRecord, TranscriptLine};
use super::replay::{Recording, ReplayError};
use super::replay_link::ReplayLink;
use crate::camera::Frame;
use crate::config::Protocol;
use crate::servo::{BusSettings, Gate, ServoBus};
use crate::sort::eyes::VisionEyes;
use crate::sort::run::{RunRig, engine_pose, execute};
use crate::sort::{Action, Engine, EngineState, FrameError, MotionStyle, Perception};
use std::collections::HashMap;

/// Where today's run first left the recording.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Divergence {
    /// `events.jsonl` or `transcript.jsonl`.
    pub file: &'static str,
    /// 1-based line of that file (its line count + 1: the recording ended there).
    pub line: usize,
    /// What the recording has there (`None`: nothing more).
    pub recorded: Option<String>,
    /// What today's run did there.
    pub today: String,
}

/// How much of the session today's run reproduced.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Retold {
    pub actions: usize,
    pub actions_matching: usize,
    pub lines: usize,
    pub lines_matching: usize,
    pub first_divergence: Option<Divergence>,
}

/// The recording as a rig: its transcript as the serial link, its frames as the camera (in
/// the order they were looked at, each decoded once however many lines name it).
struct ReplayRig<'a> {
    bus: ServoBus<ReplayLink>,
    recording: &'a Recording,
    next_frame: usize,
    decoded: HashMap<String, Frame>,
}

impl RunRig for ReplayRig<'_> {
    type Link = ReplayLink;

    fn bus(&mut self) -> &mut ServoBus<ReplayLink> {
        &mut self.bus
    }

    /// The link's clock follows the recorded lines; a wait needs nothing of it.
    fn wait_ms(&mut self, _ms: u64) {}

    fn frame(&mut self) -> Result<Frame, FrameError> {
        let record = self
            .recording
            .frames
            .get(self.next_frame)
            .ok_or(FrameError::RecordingEnded)?;
        self.next_frame += 1;
        let mut frame = match self.decoded.get(&record.frame) {
            Some(f) => f.clone(),
            None => {
                let f = self.recording.frame(record)?;
                self.decoded.insert(record.frame.clone(), f.clone());
                f
            }
        };
        frame.timestamp_ms = record.timestamp_ms;
        Ok(frame)
    }
}

/// Runs today's engine through the recorded session, one action per recorded event.
pub fn retell(
    recording: &Recording,
    events: &[EventRecord],
    transcript: Vec<TranscriptLine>,
) -> Result<Retold, ReplayError> {
    let config = &recording.config;
    let lines = transcript.len();
    let mut settings = BusSettings::from_config(config);
    // The driver of the session said HELLO or it did not (a recording from before HELLO, or
    // one made with protocol = "original"): today's driver does as that one did.
    let said_hello = transcript
        .iter()
        .any(|l| l.dir == "tx" && l.line == crate::servo::dialect::HELLO_LINE);
    settings.protocol = if said_hello {
        Protocol::Detect
    } else {
        Protocol::Original
    };
    let mut bus = ServoBus::new(ReplayLink::new(transcript), settings);
    // A connect that fails leaves the bus halted: the run starts from zeros and fails at its
    // first move, which the comparison reports.
    let _ = bus.connect();
    let gate = Gate::from_config(config);
    let mut eyes = VisionEyes::new(config).map_err(|e| ReplayError::Pipeline {
        path: recording.dir().to_path_buf(),
        message: e.to_string(),
    })?;
    let mut engine = Engine::new(config, MotionStyle::Planned, None);
    // A session on our firmware was planned for it (the transcript's HELLO says which).
    engine.plan_for(bus.firmware());
    let mut rig = ReplayRig {
        bus,
        recording,
        next_frame: 0,
        decoded: HashMap::new(),
    };
    let mut commanded = engine_pose(&mut rig, &gate, &mut engine);
    let mut actions_matching = 0;
    let mut action_divergence = None;
    for (k, recorded) in events.iter().enumerate() {
        let Some(action) = engine.next().cloned() else {
            action_divergence = Some(ended(k, recorded, engine.state()));
            break;
        };
        let outcome = execute(&mut rig, &gate, &mut eyes, &action, &commanded);
        let _ = eyes.take_last_frame();
        let (today_action, today_outcome) = (action.to_string(), outcome.to_string());
        if today_action == recorded.action && today_outcome == recorded.outcome {
            actions_matching += 1;
        } else {
            action_divergence = Some(Divergence {
                file: "events.jsonl",
                line: k + 1,
                recorded: Some(format!("{} → {}", recorded.action, recorded.outcome)),
                today: format!("{today_action} → {today_outcome}"),
            });
            break;
        }
        if let (Action::Move { joints_deg, .. }, crate::sort::Outcome::Moved) = (&action, &outcome)
        {
            commanded = *joints_deg;
        }
        engine.feed(outcome);
    }
    // Every recorded action was told again, but today's run goes on: the recording ends
    // early (its last lines cut off, or emptied).
    if action_divergence.is_none()
        && let Some(next) = engine.next()
    {
        action_divergence = Some(Divergence {
            file: "events.jsonl",
            line: events.len() + 1,
            recorded: None,
            today: next.to_string(),
        });
    }
    let link = rig.bus.transport();
    let in_transcript = |d: &super::replay_link::LineDivergence| Divergence {
        file: "transcript.jsonl",
        line: d.line,
        recorded: d.recorded.clone(),
        today: d.today.clone(),
    };
    let line_divergence = link.divergence().map(in_transcript);
    // The recorded serial lines go on after today's run ended where nothing else diverged.
    let unreproduced = link.unreproduced().as_ref().map(in_transcript);
    Ok(Retold {
        actions: events.len(),
        actions_matching,
        lines,
        lines_matching: link.matching(),
        // A serial line that differs silences the link, so the action it belongs to fails
        // too: the line is where the run left the recording.
        first_divergence: line_divergence.or(action_divergence).or(unreproduced),
    })
}

/// The engine had nothing more to do where the recording goes on.
fn ended(k: usize, recorded: &EventRecord, state: &EngineState) -> Divergence {
    let state = match state {
        EngineState::Running => "running".to_string(),
        EngineState::Finished => "finished".to_string(),
        EngineState::Aborted => "aborted".to_string(),
        EngineState::Faulted(why) => format!("faulted: {why}"),
    };
    Divergence {
        file: "events.jsonl",
        line: k + 1,
        recorded: Some(format!("{} → {}", recorded.action, recorded.outcome)),
        today: format!("no action (the run is {state})"),
    }
}
