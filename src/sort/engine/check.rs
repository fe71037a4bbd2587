//! What the engine does with a grasp check's verdict: a cube held is relaxed on and carried to
//! its bin from the lift pose; a cube of another colour caught instead goes into its own
//! colour's bin (or back where it was taken), never the target's, and the run looks again; a
//! grasp that came up empty is tried again after a look, up to `sort.max_attempts`.

use super::{Engine, LogKind};
use crate::sort::action::{Action, CubeTag, Purpose};
use crate::sort::cubes::CubeStatus;
use crate::sort::failure::Fault;
use crate::sort::observe::{GraspExpectation, GraspVerdict, Sighting, Survey};

impl Engine {
    /// Takes the grasp check's verdict in and plans what follows; the engine's cube now in the
    /// jaws, if any (it is not on the board).
    pub(super) fn checked(&mut self, cube: &CubeTag, verdict: &GraspVerdict) -> Option<usize> {
        let attempts = self.cubes.get(cube.id).map_or(0, |r| r.attempts);
        let detail = &verdict.detail;
        if verdict.undecided && self.pose_deg != self.survey_deg {
            self.say(
                LogKind::Retry,
                format!(
                    "{cube}: the lift's view cannot tell ({detail}); checking from the survey pose"
                ),
            );
            self.queue_check_from_survey(cube);
            return None;
        }
        if verdict.held {
            self.say(
                LogKind::Grasp,
                format!("{cube}: held on attempt {attempts} ({detail})"),
            );
            if attempts == 1 {
                self.first_try_successes += 1;
            }
            if let Some(r) = self.cubes.get_mut(cube.id) {
                r.status = CubeStatus::Verified;
            }
            self.queue_carry(cube);
            return Some(cube.id);
        }
        let caught = verdict
            .wrong_color
            .as_deref()
            .map(|color| self.caught_instead(cube, color));
        let what = match &caught {
            Some(other) => format!("caught {other} instead"),
            None => "not held".to_string(),
        };
        if attempts < self.max_attempts {
            self.say(
                LogKind::Retry,
                format!(
                    "{cube}: {what} on attempt {attempts} of {} ({detail}); looking again",
                    self.max_attempts
                ),
            );
            if let Some(r) = self.cubes.get_mut(cube.id) {
                r.status = CubeStatus::Queued;
            }
        } else {
            self.say(
                LogKind::Skip,
                format!("{cube}: {what} after {attempts} attempts ({detail}); giving up"),
            );
            if let Some(r) = self.cubes.get_mut(cube.id) {
                r.status = CubeStatus::Failed;
            }
            self.current = None;
        }
        match caught {
            Some(other) => {
                self.look_before_next = true;
                self.queue_caught(&other);
                Some(other.id)
            }
            None => {
                self.queue_release_and_look();
                None
            }
        }
    }

    /// The jaws closed as they are to the survey pose, where they appear below the board's
    /// near edge, clear of its cubes, and the check again there.
    fn queue_check_from_survey(&mut self, cube: &CubeTag) {
        self.push_survey(self.gripper_deg);
        self.queue.push_back(Action::Wait { ms: self.settle_ms });
        self.queue.push_back(Action::CheckGrasp {
            cube: cube.clone(),
            expected: GraspExpectation {
                color: cube.color.clone(),
                joints_deg: self.survey_deg,
                board: self.cubes.on_board(),
            },
        });
    }

    /// The cube held at the lift pose: relax the jaws there, carry it to its bin.
    fn queue_carry(&mut self, cube: &CubeTag) {
        match self.planner.place(&cube.color, &self.pose_deg) {
            Ok(place) => {
                // Relax the jaws to the hold angle so the servo does not stall on the cube.
                let here = self.waypoint_here();
                self.push_move(&here, self.hold_deg, Purpose::Relax { cube: cube.clone() });
                self.queue_place(cube, &place.above, &place.into, self.hold_deg);
            }
            Err(error) => self.fault(Fault::CannotPlace {
                cube: cube.clone(),
                checked: true,
                error,
            }),
        }
    }

    /// The engine's cube of `color` the jaws caught while aiming at `aimed`: the nearest
    /// known one on the board within `pick.caught_radius_mm` of the aim, else a new one there.
    fn caught_instead(&mut self, aimed: &CubeTag, color: &str) -> CubeTag {
        let aim = self.cubes.get(aimed.id).map(|r| r.last_seen.clone());
        let known = aim.as_ref().and_then(|s| {
            self.cubes
                .nearest_on_board(color, s.top_mm, self.caught_radius_mm, aimed.id)
        });
        let id = match (known, aim) {
            (Some(id), _) => id,
            (None, Some(s)) => self.cubes.add(Sighting {
                color: color.to_string(),
                ..s
            }),
            // The aim has no record (a skip cleared it): the cube is where the jaws are.
            (None, None) => self.cubes.add(Sighting {
                color: color.to_string(),
                top_mm: self.waypoint_here().tool_mm,
                yaw_deg: 0.0,
                pixel: [0.0, 0.0],
                area_px: 0.0,
            }),
        };
        let Some(r) = self.cubes.get_mut(id) else {
            return CubeTag {
                id,
                color: color.to_string(),
            };
        };
        r.status = CubeStatus::Verified;
        r.tag()
    }

    /// A cube caught instead of the one aimed at: into its own colour's bin, never the
    /// target's; a colour without a bin goes back where it was taken. Then the run looks again.
    fn queue_caught(&mut self, cube: &CubeTag) {
        match self.planner.place(&cube.color, &self.pose_deg) {
            Ok(place) => {
                let here = self.waypoint_here();
                self.push_move(&here, self.hold_deg, Purpose::Relax { cube: cube.clone() });
                self.queue_place(cube, &place.above, &place.into, self.hold_deg);
            }
            Err(e) => {
                self.say(
                    LogKind::Skip,
                    format!("{cube} cannot go to a bin ({e}): putting it back"),
                );
                if let Some(r) = self.cubes.get_mut(cube.id) {
                    r.status = CubeStatus::Skipped(e.to_string());
                }
                if let Some(p) = self.pick.clone() {
                    self.push_move(
                        &p.grasp,
                        self.hold_deg,
                        Purpose::PutBack { cube: cube.clone() },
                    );
                    self.push_move(&p.grasp, self.open_deg, Purpose::Release);
                    self.push_move(&p.above, self.open_deg, Purpose::Release);
                }
                self.queue_release_and_look();
            }
        }
    }

    /// What the check's frame showed of the board, taken in; whether the cube list is fresh
    /// enough to go on to the next pick without a look.
    pub(super) fn check_board(
        &mut self,
        verdict: &GraspVerdict,
        board: Option<&Survey>,
        in_jaws: Option<usize>,
    ) -> bool {
        let Some(survey) = board else {
            return false;
        };
        if !verdict.held {
            // A look follows; the frame tells where a missed cube went meanwhile.
            self.cubes
                .update_except(&survey.sightings, self.match_radius_mm, in_jaws);
            return true;
        }
        // Held: the frame from the lift pose confirms the board near the pick as the survey
        // saw it; the survey's positions (taken from the survey pose) are kept.
        let same = self
            .cubes
            .confirm(&survey.sightings, self.match_radius_mm, in_jaws);
        if !same {
            self.say(
                LogKind::Info,
                "the check's frame shows the board changed near the pick: looking again \
                 before the next pick"
                    .to_string(),
            );
        }
        same
    }
}
