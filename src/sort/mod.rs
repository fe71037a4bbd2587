//! The sort engine: a steppable pick-and-place state machine with grasp verification and
//! retries ([`Engine`]), the geometry of a pick ([`plan`]), the cubes it tracks across surveys
//! ([`cubes`]), and what it reads from the camera in its own terms ([`observe`]). It decides
//! from frames and the bus alone: the simulator's truth only ever reaches the run report.

pub mod action;
pub mod cubes;
pub mod engine;
pub mod eyes;
pub mod failure;
pub mod interpret;
pub mod joint_error;
pub mod live;
pub mod observe;
pub mod plan;
pub mod run;

pub use action::{Action, CubeTag, Outcome, Purpose};
pub use cubes::{CubeRecord, CubeStatus, Cubes};
pub use engine::{Engine, EngineState, LogKind, LogLine, MotionStyle};
pub use failure::{ActionError, Fault, FrameError, LookError};
pub use observe::{
    AlignExpectation, AlignMeasure, GraspExpectation, GraspVerdict, Perception, Sighting, Survey,
};
pub use plan::{IkChoice, PickPlan, PlacePlan, PlanError, Planner, Waypoint};
