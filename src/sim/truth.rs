//! The ground truth of a rendered frame (`truth.json`): for tests and reports only, never for
//! the decision path.

use super::arm_model::TrueArmState;
use super::render::Renderer;
use super::world::{CubePlace, World};
use crate::joint::ArmJointsDeg;
use crate::kinematics::wrap_quarter_deg;
use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTruth {
    /// The joint angles the arm was commanded to, deg.
    pub joints_deg: ArmJointsDeg,
    /// Where the arm truly was (bias, sag, play and noise applied), deg.
    pub true_joints_deg: ArmJointsDeg,
    pub camera_matrix: [[f64; 3]; 3],
    /// OpenCV k1, k2, p1, p2, k3.
    pub dist_coeffs: [f64; 5],
    pub cubes: Vec<CubeTruth>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubeTruth {
    pub color: String,
    /// Centre of the top face, robot frame, mm.
    pub robot_mm: [f64; 3],
    /// Heading of the cube's faces about robot z, folded to [-45, 45) deg.
    pub yaw_deg: f64,
    /// Projection of `robot_mm` in the distorted image, px; null behind the camera.
    pub pixel: Option<[f64; 2]>,
    /// "table" or "held".
    pub place: &'static str,
}

/// Truth for a frame rendered of `world` with the arm at `arm` (commanded to `commanded`).
pub fn frame_truth(
    world: &World,
    renderer: &Renderer,
    commanded: &ArmJointsDeg,
    arm: &TrueArmState,
) -> FrameTruth {
    let cam = renderer.camera_pose(&arm.joints_deg);
    let cubes = world
        .cubes
        .iter()
        .filter_map(|c| {
            let place = match c.place {
                CubePlace::Table => "table",
                CubePlace::Held => "held",
                CubePlace::Bin { .. } => return None,
            };
            let top = c.top_centre_mm(world.cube_size_mm);
            Some(CubeTruth {
                color: c.color.clone(),
                robot_mm: [top.x, top.y, top.z],
                yaw_deg: wrap_quarter_deg(c.yaw_deg()),
                pixel: renderer.project(&cam, &top),
                place,
            })
        })
        .collect();
    FrameTruth {
        joints_deg: *commanded,
        true_joints_deg: arm.joints_deg,
        camera_matrix: renderer.camera.matrix(),
        dist_coeffs: renderer.camera.dist,
        cubes,
    }
}
