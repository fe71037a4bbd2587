//! Why a cube is not in a bin at the end of a run: every such cube in the report has a reason,
//! from what the engine decided about it and what truly happened to it.

use crate::sort::{CubeRecord, CubeStatus, EngineState};

/// How the run ended, as far as a cube left behind is concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The engine finished: it had nothing more it wanted to do.
    Finished,
    Aborted,
    /// A fault stopped it.
    Fault,
    /// It never started: the bus could not connect.
    NotStarted,
    /// It was still running when the runner stopped it (the action cap).
    Cut,
}

impl Stop {
    pub fn of(state: &EngineState, not_started: bool) -> Stop {
        match state {
            _ if not_started => Stop::NotStarted,
            EngineState::Faulted(_) => Stop::Fault,
            EngineState::Finished => Stop::Finished,
            EngineState::Aborted => Stop::Aborted,
            EngineState::Running => Stop::Cut,
        }
    }
}

/// What is known about one cube that is not in a bin.
pub struct Left<'a> {
    /// Still in the jaws.
    pub held: bool,
    /// Why the engine gave up on it, if it did.
    pub gave_up: Option<String>,
    pub stop: Stop,
    /// Grasped, then released where no bin took it.
    pub dropped: bool,
    /// The engine's cubes that stand for it.
    pub records: &'a [&'a CubeRecord],
    /// Closings of the jaws charged to it.
    pub attempts: u32,
}

pub fn reason(l: &Left<'_>) -> String {
    if l.held {
        return "still in the jaws when the run ended".to_string();
    }
    if let Some(why) = &l.gave_up {
        return why.clone();
    }
    match l.stop {
        Stop::Fault => return "not sorted: a fault stopped the run".to_string(),
        Stop::NotStarted => return "not sorted: the run never started (no connection)".to_string(),
        Stop::Aborted => return "not sorted: the run was aborted".to_string(),
        Stop::Cut => return "not sorted: the run was cut off (too many actions)".to_string(),
        Stop::Finished => {}
    }
    if l.dropped {
        return "grasped, then released where no bin took it".to_string();
    }
    if l.records.is_empty() {
        return "never seen in a survey".to_string();
    }
    let placed = l.records.iter().any(|r| r.status == CubeStatus::Placed);
    if placed {
        return format!(
            "taken for placed, but the jaws never held it ({} attempt(s), no grasp check)",
            l.attempts
        );
    }
    if l.records.iter().all(|r| r.status == CubeStatus::Unseen) {
        return "not seen in the last survey".to_string();
    }
    format!(
        "not held after {} attempt(s); the run ended without trying again",
        l.attempts
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sort::Sighting;

    fn record(status: CubeStatus) -> CubeRecord {
        CubeRecord {
            id: 1,
            last_seen: Sighting {
                color: "red".into(),
                top_mm: [200.0, 0.0, 30.0],
                yaw_deg: 0.0,
                pixel: [0.0, 0.0],
                area_px: 1000.0,
            },
            attempts: 3,
            status,
        }
    }

    fn left<'a>(records: &'a [&'a CubeRecord], stop: Stop) -> Left<'a> {
        Left {
            held: false,
            gave_up: None,
            stop,
            dropped: false,
            records,
            attempts: 3,
        }
    }

    #[test]
    fn every_way_of_being_left_has_its_own_reason() {
        let placed = record(CubeStatus::Placed);
        let unseen = record(CubeStatus::Unseen);
        let queued = record(CubeStatus::Queued);
        let mut seen = std::collections::HashSet::new();
        let (p, u, q) = ([&placed], [&unseen], [&queued]);
        let cases = [
            left(&[], Stop::Finished),
            left(&p, Stop::Finished),
            left(&u, Stop::Finished),
            left(&q, Stop::Finished),
            left(&q, Stop::Fault),
            left(&q, Stop::Aborted),
            left(&q, Stop::Cut),
            left(&q, Stop::NotStarted),
        ];
        for case in &cases {
            let why = reason(case);
            assert!(!why.is_empty());
            assert!(seen.insert(why.clone()), "{why} twice");
        }
        assert!(reason(&cases[1]).contains("3 attempt(s)"));
    }

    #[test]
    fn the_engine_s_own_reason_and_the_jaws_come_first() {
        let queued = record(CubeStatus::Queued);
        let q = [&queued];
        let mut l = left(&q, Stop::Fault);
        l.gave_up = Some("out of reach".into());
        assert_eq!(reason(&l), "out of reach");
        l.held = true;
        assert!(reason(&l).contains("jaws"));
    }
}
