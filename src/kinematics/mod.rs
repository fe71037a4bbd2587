//! Kinematics of the arm: DH forward kinematics, analytic IK candidates checked by FK, and the
//! position-dependent corrections from the config.

mod corrections;
mod fk;
mod ik;
mod sag;

pub use corrections::apply_corrections;
pub use fk::{DhChain, ToolPose, wrap_deg, wrap_quarter_deg};
pub use ik::{Arm, BaseBranch, Branch, ElbowBranch, IkCandidate, IkSolution, Rejection};
pub use sag::{Payload, compensate_sag, shoulder_sag_deg};
