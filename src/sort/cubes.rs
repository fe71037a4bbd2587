//! The cubes the engine knows about, kept across surveys: a sighting close to a known cube of the
//! same colour is that cube (it may have been pushed a little by a missed grasp); anything else
//! is a new cube. A cube that is not seen again is not chased.

use super::action::CubeTag;
use super::observe::Sighting;

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CubeStatus {
    /// Waiting to be picked.
    Queued,
    /// Being picked now.
    Picking,
    /// The grasp check saw it in the jaws.
    Verified,
    /// Dropped in its bin.
    Placed,
    /// Given up: out of reach, no bin, skipped by the operator (the reason).
    Skipped(String),
    /// Not held after the allowed attempts.
    Failed,
    /// Not seen in the last survey (moved away or taken off the board).
    Unseen,
}

impl CubeStatus {
    /// Still on the board and worth looking for.
    fn on_board(&self) -> bool {
        !matches!(self, CubeStatus::Placed | CubeStatus::Verified)
    }

    pub fn label(&self) -> &'static str {
        match self {
            CubeStatus::Queued => "queued",
            CubeStatus::Picking => "picking",
            CubeStatus::Verified => "verified",
            CubeStatus::Placed => "placed",
            CubeStatus::Skipped(_) => "skipped",
            CubeStatus::Failed => "failed",
            CubeStatus::Unseen => "unseen",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct CubeRecord {
    pub id: usize,
    pub last_seen: Sighting,
    pub attempts: u32,
    pub status: CubeStatus,
}

impl CubeRecord {
    /// Why the engine gave up on this cube, if it did.
    pub fn gave_up_reason(&self) -> Option<String> {
        match &self.status {
            CubeStatus::Skipped(why) => Some(why.clone()),
            CubeStatus::Failed => Some(format!("not held after {} attempt(s)", self.attempts)),
            _ => None,
        }
    }

    pub fn tag(&self) -> CubeTag {
        CubeTag {
            id: self.id,
            color: self.last_seen.color.clone(),
        }
    }
}

/// Every cube seen so far, by id (from 1, in the order first seen).
#[derive(Debug, Clone, Default)]
pub struct Cubes {
    records: Vec<CubeRecord>,
}

impl Cubes {
    pub fn all(&self) -> &[CubeRecord] {
        &self.records
    }

    pub fn get(&self, id: usize) -> Option<&CubeRecord> {
        self.records.iter().find(|r| r.id == id)
    }

    pub fn get_mut(&mut self, id: usize) -> Option<&mut CubeRecord> {
        self.records.iter_mut().find(|r| r.id == id)
    }

    /// Folds one survey in: each sighting updates the nearest known cube of its colour within
    /// `radius_mm` (each known cube at most once), or becomes a new cube. Known cubes on the
    /// board that were not seen become [`CubeStatus::Unseen`]; seen again, they are queued.
    pub fn update(&mut self, sightings: &[Sighting], radius_mm: f64) {
        let matched = self.fold(sightings, radius_mm, None);
        for (r, seen) in self.records.iter_mut().zip(&matched) {
            if !seen && matches!(r.status, CubeStatus::Queued | CubeStatus::Picking) {
                r.status = CubeStatus::Unseen;
            }
        }
    }

    /// Folds in what a grasp-check frame shows: the cube in the jaws (`held`, when the check
    /// found one) is not on the board, and the cubes the jaws hide are not taken as gone. A
    /// missed cube is still on the board and is matched as any other.
    pub fn update_except(&mut self, sightings: &[Sighting], radius_mm: f64, held: Option<usize>) {
        self.fold(sightings, radius_mm, held);
    }

    /// Whether every sighting is a known cube on the board (its colour within `radius_mm` of
    /// where it was last seen, each cube at most once, `except` not among them): nothing new,
    /// nothing moved far. The records are left as they are.
    pub fn confirm(&self, sightings: &[Sighting], radius_mm: f64, except: Option<usize>) -> bool {
        let mut taken: Vec<bool> = self.records.iter().map(|r| Some(r.id) == except).collect();
        sightings.iter().all(|s| {
            let nearest = self
                .records
                .iter()
                .enumerate()
                .filter(|(i, r)| {
                    !taken.get(*i).copied().unwrap_or(true)
                        && r.status.on_board()
                        && r.last_seen.color == s.color
                })
                .map(|(i, r)| (i, distance_xy(&r.last_seen.top_mm, &s.top_mm)))
                .filter(|(_, d)| *d <= radius_mm)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match nearest.and_then(|(i, _)| taken.get_mut(i)) {
                Some(flag) => {
                    *flag = true;
                    true
                }
                None => false,
            }
        })
    }

    /// Matches each sighting to a known cube or adds it; which records were seen.
    fn fold(&mut self, sightings: &[Sighting], radius_mm: f64, except: Option<usize>) -> Vec<bool> {
        let mut matched: Vec<bool> = self.records.iter().map(|r| Some(r.id) == except).collect();
        for s in sightings {
            let nearest = self
                .records
                .iter()
                .enumerate()
                .filter(|(i, r)| {
                    !matched.get(*i).copied().unwrap_or(true)
                        && r.status.on_board()
                        && r.last_seen.color == s.color
                })
                .map(|(i, r)| (i, distance_xy(&r.last_seen.top_mm, &s.top_mm)))
                .filter(|(_, d)| *d <= radius_mm)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match nearest {
                Some((i, _)) => {
                    if let (Some(flag), Some(r)) = (matched.get_mut(i), self.records.get_mut(i)) {
                        *flag = true;
                        r.last_seen = s.clone();
                        if r.status == CubeStatus::Unseen {
                            r.status = CubeStatus::Queued;
                        }
                    }
                }
                None => {
                    let id = self.records.len() + 1;
                    self.records.push(CubeRecord {
                        id,
                        last_seen: s.clone(),
                        attempts: 0,
                        status: CubeStatus::Queued,
                    });
                    matched.push(true);
                }
            }
        }
        if let Some(i) = except.and_then(|id| self.records.iter().position(|r| r.id == id))
            && let Some(flag) = matched.get_mut(i)
        {
            *flag = false; // not seen, only kept out of the matching
        }
        matched
    }

    /// Where the cubes still on the board were last seen (queued, unseen or given up: not in
    /// the jaws or a bin).
    pub fn on_board(&self) -> Vec<Sighting> {
        self.records
            .iter()
            .filter(|r| r.status.on_board())
            .map(|r| r.last_seen.clone())
            .collect()
    }

    /// The cube of `color` on the board nearest to `at_mm` (xy) within `radius_mm`, other than
    /// `except`.
    pub fn nearest_on_board(
        &self,
        color: &str,
        at_mm: [f64; 3],
        radius_mm: f64,
        except: usize,
    ) -> Option<usize> {
        self.records
            .iter()
            .filter(|r| r.id != except && r.status.on_board() && r.last_seen.color == color)
            .map(|r| (r.id, distance_xy(&r.last_seen.top_mm, &at_mm)))
            .filter(|(_, d)| *d <= radius_mm)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(id, _)| id)
    }

    /// A cube no survey told apart (caught in the jaws instead of another): queued, its id.
    pub fn add(&mut self, seen: Sighting) -> usize {
        let id = self.records.len() + 1;
        self.records.push(CubeRecord {
            id,
            last_seen: seen,
            attempts: 0,
            status: CubeStatus::Queued,
        });
        id
    }

    /// The next cube to pick: `prefer` (the one just tried) while it is queued, else the first
    /// queued one.
    pub fn next_queued(&self, prefer: Option<usize>) -> Option<usize> {
        let queued = |r: &&CubeRecord| r.status == CubeStatus::Queued;
        prefer
            .and_then(|id| self.get(id).filter(queued).map(|r| r.id))
            .or_else(|| self.records.iter().find(queued).map(|r| r.id))
    }
}

fn distance_xy(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(color: &str, x: f64, y: f64) -> Sighting {
        Sighting {
            color: color.into(),
            top_mm: [x, y, 30.0],
            yaw_deg: 0.0,
            pixel: [0.0, 0.0],
            area_px: 1000.0,
        }
    }

    #[test]
    fn a_nearby_sighting_of_the_same_colour_is_the_same_cube() {
        let mut cubes = Cubes::default();
        cubes.update(&[seen("red", 200.0, 0.0), seen("blue", 250.0, 50.0)], 20.0);
        assert_eq!(cubes.all().len(), 2);
        // Pushed 8 mm by a missed grasp: the same cube. Another colour there: a new one.
        cubes.update(
            &[
                seen("red", 208.0, 0.0),
                seen("blue", 250.0, 50.0),
                seen("green", 201.0, 0.0),
            ],
            20.0,
        );
        assert_eq!(cubes.all().len(), 3);
        assert_eq!(cubes.get(1).unwrap().last_seen.top_mm[0], 208.0);
    }

    #[test]
    fn an_unseen_cube_is_not_chosen_until_it_is_seen_again() {
        let mut cubes = Cubes::default();
        cubes.update(&[seen("red", 200.0, 0.0), seen("red", 300.0, 0.0)], 20.0);
        cubes.update(&[seen("red", 300.0, 0.0)], 20.0);
        assert_eq!(cubes.get(1).unwrap().status, CubeStatus::Unseen);
        assert_eq!(cubes.next_queued(Some(1)), Some(2));
        cubes.update(&[seen("red", 201.0, 0.0), seen("red", 300.0, 0.0)], 20.0);
        assert_eq!(cubes.next_queued(Some(1)), Some(1));
    }

    #[test]
    fn two_sightings_never_update_one_cube() {
        let mut cubes = Cubes::default();
        cubes.update(&[seen("red", 200.0, 0.0)], 20.0);
        cubes.update(&[seen("red", 205.0, 0.0), seen("red", 195.0, 0.0)], 20.0);
        assert_eq!(cubes.all().len(), 2);
    }

    #[test]
    fn a_missed_cube_seen_in_the_grasp_check_frame_is_the_same_cube() {
        let mut cubes = Cubes::default();
        cubes.update(&[seen("blue", 250.0, 0.0), seen("red", 200.0, 50.0)], 20.0);
        // Missed: the check frame shows blue where it was; no new cube.
        cubes.update_except(
            &[seen("blue", 251.0, 0.0), seen("red", 200.0, 50.0)],
            20.0,
            None,
        );
        assert_eq!(cubes.all().len(), 2);
        // Held: blue is in the jaws, so a blue sighting there is another cube.
        cubes.update_except(&[seen("blue", 251.0, 0.0)], 20.0, Some(1));
        assert_eq!(cubes.all().len(), 3);
        assert_eq!(
            cubes.get(2).unwrap().status,
            CubeStatus::Queued,
            "hidden, not gone"
        );
    }

    #[test]
    fn a_check_frame_confirms_the_board_only_when_nothing_is_new_or_moved_far() {
        let mut cubes = Cubes::default();
        cubes.update(&[seen("red", 200.0, 0.0), seen("blue", 250.0, 50.0)], 20.0);
        assert!(cubes.confirm(&[seen("blue", 255.0, 50.0)], 20.0, Some(1)));
        assert!(cubes.confirm(&[], 20.0, Some(1)), "nothing in view");
        assert!(
            !cubes.confirm(&[seen("blue", 280.0, 50.0)], 20.0, Some(1)),
            "moved far"
        );
        assert!(
            !cubes.confirm(&[seen("red", 200.0, 0.0)], 20.0, Some(1)),
            "red is in the jaws: this is another red cube"
        );
        let twice = [seen("blue", 250.0, 50.0), seen("blue", 251.0, 50.0)];
        assert!(!cubes.confirm(&twice, 20.0, None), "one cube seen twice");
        assert_eq!(
            cubes.get(2).unwrap().last_seen.top_mm[0],
            250.0,
            "positions kept"
        );
    }
}
