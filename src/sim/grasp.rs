//! Gripper geometry and grasp physics: where the jaws are for a tool pose, and whether closing
//! them there grasps a cube (centre within tolerances across and along the jaws and in height,
//! faces aligned with the jaws mod 90 deg), misses it cleanly, or strikes and shoves it.

use crate::config::{Config, Sim};
use crate::kinematics::wrap_quarter_deg;
use nalgebra::{Isometry3, Translation3, Vector3};

/// How close to the jaw centre a cube must be to be grasped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspTolerances {
    pub across_mm: f64,
    pub along_mm: f64,
    pub height_mm: f64,
    pub yaw_deg: f64,
}

/// The jaws, from `[sim.gripper]` and `[gripper]`. Jaw frame: the pads' centre, y the closing
/// direction (across), x along the jaw faces, z the approach (frame 5's axes).
#[derive(Debug, Clone, PartialEq)]
pub struct GripperGeometry {
    pub open_gap_mm: f64,
    pub pad_depth_mm: f64,
    pub finger_length_mm: f64,
    pub finger_width_mm: f64,
    pub finger_thickness_mm: f64,
    pub tolerances: GraspTolerances,
    pub miss_push_mm: f64,
    /// Gripper angles (true, deg) of the open and the fully closed jaws.
    pub open_deg: f64,
    pub closed_deg: f64,
    pub cube_size_mm: f64,
}

impl GripperGeometry {
    pub fn from_config(config: &Config, sim: &Sim) -> Self {
        let g = &sim.gripper;
        GripperGeometry {
            open_gap_mm: g.open_gap_mm,
            pad_depth_mm: g.pad_depth_mm,
            finger_length_mm: g.finger_length_mm,
            finger_width_mm: g.finger_width_mm,
            finger_thickness_mm: g.finger_thickness_mm,
            tolerances: GraspTolerances {
                across_mm: g.across_tol_mm,
                along_mm: g.along_tol_mm,
                height_mm: g.height_tol_mm,
                yaw_deg: g.yaw_tol_deg,
            },
            miss_push_mm: g.miss_push_mm,
            open_deg: config.gripper.open_deg,
            closed_deg: config.gripper.closed_deg,
            cube_size_mm: sim.cube_size_mm,
        }
    }

    /// The jaw frame for a tool pose (frame 5): the pads' centre, `pad_depth_mm` along z.
    pub fn jaw_frame(&self, tool: &Isometry3<f64>) -> Isometry3<f64> {
        tool * Translation3::new(0.0, 0.0, self.pad_depth_mm)
    }

    /// Gap between the jaws with nothing between them, for a true gripper angle (deg).
    pub fn free_gap_mm(&self, gripper_deg: f64) -> f64 {
        let span = self.closed_deg - self.open_deg;
        let closing = if span.abs() < 1e-9 {
            0.0
        } else {
            (gripper_deg - self.open_deg) / span
        };
        (self.open_gap_mm * (1.0 - closing)).clamp(0.0, self.open_gap_mm)
    }
}

/// A cube centre and yaw relative to the jaw frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawOffset {
    /// Along the closing direction (jaw y), mm.
    pub across_mm: f64,
    /// Along the jaw faces (jaw x), mm.
    pub along_mm: f64,
    /// Along the approach (jaw z): positive when the cube centre lies beyond the pads, that is
    /// lower for a downward approach, mm.
    pub height_mm: f64,
    /// The jaws' closing direction against the nearest cube face normal, in [-45, 45) deg.
    pub yaw_deg: f64,
}

/// Why closing the jaws did not grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissReason {
    /// No cube near the jaws.
    NoCube,
    Across(JawOffset),
    Along(JawOffset),
    Height(JawOffset),
    Yaw(JawOffset),
}

/// The cube pose `cube` (box frame, centre) seen from the jaw frame `jaws`.
pub fn jaw_offset(jaws: &Isometry3<f64>, cube: &Isometry3<f64>) -> JawOffset {
    let local = jaws.inverse() * cube;
    let p = local.translation.vector;
    // The closing direction expressed in the cube's frame, projected onto the cube's own
    // horizontal plane (its faces' normals x and y): the yaw that matters for a flat cube.
    let closing_in_cube = cube.rotation.inverse() * (jaws.rotation * Vector3::y());
    let yaw = closing_in_cube.y.atan2(closing_in_cube.x).to_degrees();
    JawOffset {
        across_mm: p.y,
        along_mm: p.x,
        height_mm: p.z,
        yaw_deg: wrap_quarter_deg(yaw),
    }
}

/// The verdict for a cube at `offset` from the jaw centre.
pub fn judge(offset: &JawOffset, tol: &GraspTolerances) -> Result<(), MissReason> {
    if offset.height_mm.abs() > tol.height_mm {
        Err(MissReason::Height(*offset))
    } else if offset.across_mm.abs() > tol.across_mm {
        Err(MissReason::Across(*offset))
    } else if offset.along_mm.abs() > tol.along_mm {
        Err(MissReason::Along(*offset))
    } else if offset.yaw_deg.abs() > tol.yaw_deg {
        Err(MissReason::Yaw(*offset))
    } else {
        Ok(())
    }
}

impl GripperGeometry {
    /// Whether the closing jaws touch a cube at `offset` at all: a finger sweeps the band
    /// across the open gap, as wide as the finger and as long as it reaches.
    pub fn strikes(&self, offset: &JawOffset) -> bool {
        let half = self.cube_size_mm / 2.0;
        let reach_across = self.open_gap_mm / 2.0 + self.finger_thickness_mm + half;
        let reach_along = self.finger_width_mm / 2.0 + half;
        // The fingers span from the tool point to finger_length beyond it; the pads' centre
        // (the jaw frame's origin) lies pad_depth beyond the tool point.
        let finger_near = -self.pad_depth_mm;
        let finger_far = self.finger_length_mm - self.pad_depth_mm;
        offset.across_mm.abs() < reach_across
            && offset.along_mm.abs() < reach_along
            && offset.height_mm + half > finger_near
            && offset.height_mm - half < finger_far
    }

    /// Where a struck cube is shoved, in the robot frame: along the closing direction projected
    /// onto the table, away from the jaw centre, by `miss_push_mm`.
    pub fn push_mm(&self, jaws: &Isometry3<f64>, offset: &JawOffset) -> Vector3<f64> {
        let closing = jaws.rotation * Vector3::y();
        let flat = Vector3::new(closing.x, closing.y, 0.0);
        let dir = if flat.norm() < 1e-6 {
            Vector3::x()
        } else {
            flat.normalize()
        };
        let sign = if offset.across_mm < 0.0 { -1.0 } else { 1.0 };
        dir * (sign * self.miss_push_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_wrap_folds_every_quarter_turn() {
        assert!((wrap_quarter_deg(90.0)).abs() < 1e-12);
        assert!((wrap_quarter_deg(100.0) - 10.0).abs() < 1e-12);
        assert!((wrap_quarter_deg(-50.0) - 40.0).abs() < 1e-12);
        assert!((wrap_quarter_deg(45.0) + 45.0).abs() < 1e-12);
    }
}
