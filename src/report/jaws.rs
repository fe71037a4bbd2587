//! What the jaws truly did, from the simulator's events (Grasped, Missed, Released): every
//! closing with the true cube it closed on or struck and the engine's cube (and colour) it was
//! aimed at, whether they hold a cube now and of which colour, where released cubes went, and
//! which cubes a miss shoved since the last survey look. The run report's attempts, first-try
//! successes and wrong-colour catches come from here, never from the engine's verdicts.

use crate::sim::backend::RigEvent;
use crate::sim::world::DropOutcome;

/// One closing of the jaws.
#[derive(Debug, Clone, PartialEq)]
pub struct Closing {
    /// The engine's cube (its record id) the action that closed them was for.
    pub aimed: Option<usize>,
    /// The colour the engine aimed at.
    pub aimed_color: Option<String>,
    /// The true cube (the simulator's index) they closed on or struck; none: empty air.
    pub touched: Option<usize>,
    /// The colour of the cube they closed on, when they hold it.
    pub grasped_color: Option<String>,
    pub grasped: bool,
    /// Aimed at a cube a miss had shoved since the last survey look (its position stale).
    pub after_unseen_nudge: bool,
}

/// What the engine aimed the action at: its cube and that cube's colour.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Aim {
    pub record: Option<usize>,
    pub color: Option<String>,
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
    /// The true cube in the jaws and its colour.
    held: Option<(usize, String)>,
    /// Cubes released where no bin took them.
    dropped_on_table: Vec<usize>,
    /// Shoved by a miss since the last survey look: the true cube and the engine's cube the
    /// miss was aimed at.
    nudged: Vec<(usize, Option<usize>)>,
}

impl Jaws {
    /// Folds in the events that happened while the engine's action aimed at `aim` ran.
    pub fn on_events(&mut self, aim: &Aim, events: &[RigEvent]) {
        for e in events {
            match e {
                RigEvent::Grasped { cube, color, .. } => {
                    self.held = Some((*cube, color.clone()));
                    let closing = self.closing(aim, Some(*cube), Some(color.clone()));
                    self.closings.push(closing);
                }
                RigEvent::Missed { cube, .. } => {
                    let closing = self.closing(aim, *cube, None);
                    self.closings.push(closing);
                    if let Some(c) = cube {
                        self.nudged.push((*c, aim.record));
                    }
                }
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

    fn closing(&self, aim: &Aim, touched: Option<usize>, grasped_color: Option<String>) -> Closing {
        let after_unseen_nudge = self.nudged.iter().any(|(cube, record)| {
            touched == Some(*cube) || (record.is_some() && *record == aim.record)
        });
        Closing {
            aimed: aim.record,
            aimed_color: aim.color.clone(),
            touched,
            grasped: grasped_color.is_some(),
            grasped_color,
            after_unseen_nudge,
        }
    }

    /// A survey look: the engine has seen where every shoved cube lies now.
    pub fn on_look(&mut self) {
        self.nudged.clear();
    }

    /// The colour of the cube in the jaws now.
    pub fn held_color(&self) -> Option<&str> {
        self.held.as_ref().map(|(_, c)| c.as_str())
    }

    /// Closings that took a cube of another colour than the one aimed at.
    pub fn wrong_color_catches(&self) -> u32 {
        self.closings
            .iter()
            .filter(|c| match (&c.grasped_color, &c.aimed_color) {
                (Some(got), Some(aimed)) => got != aimed,
                _ => false,
            })
            .count() as u32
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

    fn at(record: usize) -> Aim {
        Aim {
            record: Some(record),
            color: Some("red".into()),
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
        jaws.on_events(&at(1), &[missed(None)]);
        jaws.on_events(&at(1), &[missed(None)]);
        jaws.on_events(&at(1), &[grasped(0)]);
        assert_eq!(jaws.held_color(), Some("red"));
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
        jaws.on_events(&at(2), &[grasped(1)]);
        let t = jaws.tally(1, &|_| None);
        assert_eq!((t.attempts, t.first_try), (1, true));
        let dropped = RigEvent::Released {
            at_ms: 0,
            outcome: DropOutcome::OnTable {
                cube: 1,
                position_mm: nalgebra::Vector3::zeros(),
            },
        };
        jaws.on_events(&at(2), &[dropped]);
        assert_eq!(jaws.held_color(), None);
        assert!(jaws.dropped_on_table(1));
    }

    #[test]
    fn a_closing_that_struck_another_cube_is_that_cube_s_attempt() {
        let mut jaws = Jaws::default();
        jaws.on_events(&at(1), &[missed(Some(3))]);
        jaws.on_events(&at(1), &[grasped(0)]);
        let t = jaws.tally(3, &|_| Some(0));
        assert_eq!((t.attempts, t.first_try), (1, false));
        let t = jaws.tally(0, &|_| Some(0));
        assert_eq!((t.attempts, t.first_try), (1, true));
    }

    #[test]
    fn a_catch_of_another_colour_and_a_pick_after_an_unseen_nudge_are_counted() {
        let mut jaws = Jaws::default();
        let yellow = Aim {
            record: Some(1),
            color: Some("yellow".into()),
        };
        // The miss shoves true cube 0; the next closing aimed at the same cube, no look between.
        jaws.on_events(&yellow, &[missed(Some(0))]);
        jaws.on_events(&yellow, &[grasped(0)]);
        assert!(jaws.closings()[1].after_unseen_nudge);
        assert_eq!(jaws.wrong_color_catches(), 1, "a red cube for a yellow aim");
        assert_eq!(jaws.held_color(), Some("red"));
        jaws.on_look();
        jaws.on_events(&at(2), &[grasped(3)]);
        assert!(!jaws.closings()[2].after_unseen_nudge, "looked since");
        assert_eq!(jaws.wrong_color_catches(), 1);
    }
}
