//! Board registration: the board's pose in the camera.
//!
//! Three methods, one file each: the empty board's whole grid (`chessboard`, OpenCV's
//! `findChessboardCorners`), the occlusion-tolerant corners tracked from a prior pose
//! (`tracked`), and the ArUco markers on the paper margin (`aruco`). PnP is shared (`solve`).
//! A chessboard pose is then judged as a whole (`board_check`): a grid shifted by whole
//! squares fits the inner corners as well as the true one, so a pose is kept only when the
//! squares and the paper around them say it is the one, and refused when a twin scores alike.

mod aruco;
mod board_check;
mod chessboard;
mod gray_view;
mod solve;
mod tracked;

pub use board_check::{PoseCheck, RunnerUp};

use super::geometry::{BoardPose, Intrinsics};
use super::markers::MarkerLayout;
use crate::config::Registration;
use crate::workspace::{BoardGeometry, Feature};
use nalgebra::Vector3;

/// The fewest corners an intermediate pose of the tracked method may rest on (a planar pose
/// needs four; two more guard against a degenerate set).
const MIN_POSE_CORNERS: usize = 6;

/// How the pose was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// `findChessboardCorners` on an unobstructed board.
    Chessboard,
    /// Predicted corners refined one by one (tolerates occlusion).
    Tracked,
    /// The corners of the ArUco markers on the paper margin.
    Aruco,
}

/// A board pose solved in this frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardFix {
    pub pose: BoardPose,
    pub corners_used: usize,
    pub rms_px: f64,
    pub source: PoseSource,
    /// Refined image corners that were used (distorted pixels), for overlays.
    pub corners_px: Vec<[f64; 2]>,
    /// The board feature each of `corners_px` is (`BoardGeometry::features`; empty for the
    /// markers' corners).
    pub corner_ids: Vec<usize>,
    /// How the whole board judged the pose (checkerboard methods).
    pub check: Option<PoseCheck>,
}

/// Why a frame gave no pose.
#[derive(Debug, Clone, PartialEq)]
pub struct RegistrationMiss {
    pub corners_found: usize,
    pub rms_px: Option<f64>,
    pub reason: String,
}

pub struct Registrar<'a> {
    pub intrinsics: &'a Intrinsics,
    pub board: &'a BoardGeometry,
    pub settings: &'a Registration,
    /// The ArUco layout (`[workspace.aruco]`), for the marker method.
    pub markers: Option<&'a MarkerLayout>,
    /// Fewest markers the marker method trusts a pose from.
    pub min_markers: usize,
}

impl Registrar<'_> {
    /// Distorted pixels of every inner corner under `pose`.
    pub fn predict(&self, pose: &BoardPose) -> Vec<[f64; 2]> {
        self.board
            .corners()
            .iter()
            .map(|c| {
                self.intrinsics
                    .project(&(pose * c))
                    .unwrap_or([f64::NAN; 2])
            })
            .collect()
    }

    /// Distorted pixels of every feature (inner corners, then the rim's) under `pose`.
    pub(super) fn predict_features(&self, pose: &BoardPose, features: &[Feature]) -> Vec<[f64; 2]> {
        features
            .iter()
            .map(|f| {
                self.intrinsics
                    .project(&(pose * f.at))
                    .unwrap_or([f64::NAN; 2])
            })
            .collect()
    }

    /// Diagonal sample offsets (px) of every feature under `pose`: (+x+y, -x-y, +x-y, -x+y)
    /// at `saddle_offset_squares` of a square, relative to the feature's own projection.
    fn diagonals(
        &self,
        pose: &BoardPose,
        features: &[Feature],
        squares: f64,
    ) -> Vec<Option<[[f64; 2]; 4]>> {
        let d = squares * self.board.square_mm;
        features
            .iter()
            .map(|f| {
                let c = f.at;
                let centre = self.intrinsics.project(&(pose * c))?;
                let mut out = [[0.0; 2]; 4];
                for (slot, (sx, sy)) in
                    out.iter_mut()
                        .zip([(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)])
                {
                    let q = c + Vector3::new(sx * d, sy * d, 0.0);
                    let px = self.intrinsics.project(&(pose * q))?;
                    *slot = [px[0] - centre[0], px[1] - centre[1]];
                }
                Some(out)
            })
            .collect()
    }
}
