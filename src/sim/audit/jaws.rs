//! What the jaws truly did, from the simulator's events (Grasped, Missed, Released): every
//! closing with the true cube it closed on or struck and the engine's cube it was aimed at,
//! whether they hold a cube now, and where released cubes went. The run report's attempts and
//! first-try successes come from here, never from the engine's verdicts.

use crate::sim::backend::RigEvent;
use crate::sim::world::DropOutcome;

/// One closing of the jaws.
#[derive(Debug, Clone, PartialEq)]
pub struct Closing {
    /// The engine's cube (its record id) the action that closed them was for.
    pub aimed: Option<usize>,
    /// The true cube (the simulator's index) they closed on or struck; none: empty air.
    pub touched: Option<usize>,
    pub grasped: bool,
}

/// A true cube's share of the closings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tally {
    pub attempts: u32,
    /// The first closing charged to it held it.
    pub first_try: bool,
}

#[derive(Debug, Clone, Default)]
pub struct Jaws {
    closings: Vec<Closing>,
    held: Option<usize>,
    /// Cubes released where no bin took them.
    dropped_on_table: Vec<usize>,
}

impl Jaws {
    /// Folds in the events that happened while the engine's action for cube `aimed` ran.
    pub fn on_events(&mut self, aimed: Option<usize>, events: &[RigEvent]) {
        for e in events {
            match e {
                RigEvent::Grasped { cube, .. } => {
                    self.held = Some(*cube);
                    self.closings.push(Closing {
                        aimed,
                        touched: Some(*cube),
                        grasped: true,
                    });
                }
                RigEvent::Missed { cube, .. } => self.closings.push(Closing {
                    aimed,
                    touched: *cube,
                    grasped: false,
                }),
                RigEvent::Released { outcome, .. } => {
                    self.held = None;
                    if let DropOutcome::OnTable { cube, .. } = outcome {
                        self.dropped_on_table.push(*cube);
                    }
                }
                RigEvent::GripperStalled { .. } => {}
            }
        }
    }

    /// The true cube in the jaws now.
    pub fn held(&self) -> Option<usize> {
        self.held
    }

    pub fn closings(&self) -> &[Closing] {
        &self.closings
    }

    pub fn dropped_on_table(&self, cube: usize) -> bool {
        self.dropped_on_table.contains(&cube)
    }

    /// The first true cube a closing aimed at engine cube `record` touched.
    pub fn touched_for(&self, record: usize) -> Option<usize> {
        self.closings
            .iter()
            .filter(|c| c.aimed == Some(record))
            .find_map(|c| c.touched)
    }

    /// The closings charged to true cube `cube`: those that touched it, and those on empty air
    /// aimed at an engine cube that `link` says is this one.
    pub fn tally(&self, cube: usize, link: &dyn Fn(usize) -> Option<usize>) -> Tally {
        let mut charged = self
            .closings
            .iter()
            .filter(|c| c.touched.or_else(|| c.aimed.and_then(link)) == Some(cube));
        let Some(first) = charged.next() else {
            return Tally::default();
        };
        Tally {
            attempts: 1 + charged.count() as u32,
            first_try: first.grasped && first.touched == Some(cube),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grasp::MissReason;

    fn grasped(cube: usize) -> RigEvent {
        RigEvent::Grasped {
            at_ms: 0,
            cube,
            color: "red".into(),
        }
    }

    fn missed(cube: Option<usize>) -> RigEvent {
        RigEvent::Missed {
            at_ms: 0,
            cube,
            reason: MissReason::NoCube,
        }
    }

    #[test]
    fn closings_on_empty_air_are_charged_to_the_cube_aimed_at() {
        let mut jaws = Jaws::default();
        // Engine cube 1 is true cube 0: two misses in the air, then the grasp.
        jaws.on_events(Some(1), &[missed(None)]);
        jaws.on_events(Some(1), &[missed(None)]);
        jaws.on_events(Some(1), &[grasped(0)]);
        assert_eq!(jaws.held(), Some(0));
        assert_eq!(jaws.touched_for(1), Some(0));
        let link = |r: usize| jaws.touched_for(r);
        let t = jaws.tally(0, &link);
        assert_eq!(t.attempts, 3);
        assert!(!t.first_try, "held on the third closing only");
        assert_eq!(jaws.tally(1, &link), Tally::default());
    }

    #[test]
    fn a_first_closing_that_holds_is_a_first_try_success() {
        let mut jaws = Jaws::default();
        jaws.on_events(Some(2), &[grasped(1)]);
        let t = jaws.tally(1, &|_| None);
        assert_eq!((t.attempts, t.first_try), (1, true));
        let dropped = RigEvent::Released {
            at_ms: 0,
            outcome: DropOutcome::OnTable {
                cube: 1,
                position_mm: nalgebra::Vector3::zeros(),
            },
        };
        jaws.on_events(Some(2), &[dropped]);
        assert_eq!(jaws.held(), None);
        assert!(jaws.dropped_on_table(1));
    }

    #[test]
    fn a_closing_that_struck_another_cube_is_that_cube_s_attempt() {
        let mut jaws = Jaws::default();
        jaws.on_events(Some(1), &[missed(Some(3))]);
        jaws.on_events(Some(1), &[grasped(0)]);
        let t = jaws.tally(3, &|_| Some(0));
        assert_eq!((t.attempts, t.first_try), (1, false));
        let t = jaws.tally(0, &|_| Some(0));
        assert_eq!((t.attempts, t.first_try), (1, true));
    }
}
