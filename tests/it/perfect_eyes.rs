//! A perception double for the sort tests: sees exactly what is on the board (the test reads
//! the simulator's truth so that only the engine and its geometry are under test; the engine
//! itself never sees it).

use visarm::camera::Frame;
use visarm::joint::ArmJointsDeg;
use visarm::sim::backend::Truth;
use visarm::sim::world::CubePlace;
use visarm::sort::{GraspExpectation, GraspVerdict, Perception, Sighting, Survey};

/// Sees exactly what is on the board.
pub struct PerfectEyes {
    pub truth: Truth,
    pub size_mm: f64,
}

impl Perception for PerfectEyes {
    fn survey(&mut self, _: &Frame, _: &ArmJointsDeg) -> Result<Survey, visarm::sort::LookError> {
        let scene = self.truth.scene();
        let sightings = scene
            .world
            .cubes
            .iter()
            .filter(|c| c.place == CubePlace::Table)
            .map(|c| {
                let top = c.top_centre_mm(self.size_mm);
                Sighting {
                    color: c.color.clone(),
                    top_mm: [top.x, top.y, top.z],
                    yaw_deg: c.yaw_deg(),
                    pixel: [0.0, 0.0],
                    area_px: 0.0,
                }
            })
            .collect();
        Ok(Survey {
            sightings,
            registration: "perfect".into(),
            maybe_hidden: Vec::new(),
        })
    }
    /// The colour truly in the jaws: the one aimed at is held, another is a wrong catch.
    fn grasp(
        &mut self,
        _: &Frame,
        expected: &GraspExpectation,
    ) -> Result<GraspVerdict, visarm::sort::LookError> {
        let scene = self.truth.scene();
        let color = scene
            .world
            .held()
            .and_then(|i| scene.world.cubes.get(i))
            .map(|c| c.color.clone());
        Ok(GraspVerdict {
            held: color.as_deref() == Some(expected.color.as_str()),
            detail: "truth".into(),
            wrong_color: color.filter(|c| *c != expected.color),
            undecided: false,
        })
    }
}
