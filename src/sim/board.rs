//! The checkerboard workspace placed in the robot frame, from `[board]`.

use crate::config::Board;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion};

/// Board frame: origin at the first inner corner, x along the long side, z = x cross y into
/// the table (so robot z = -board z for the shipped placement; the camera is at negative z).
#[derive(Debug, Clone, PartialEq)]
pub struct BoardGeometry {
    pub squares_x: u32,
    pub squares_y: u32,
    pub square_mm: f64,
    /// robot = to_robot * board.
    pub to_robot: Isometry3<f64>,
}

impl BoardGeometry {
    pub fn from_config(board: &Board) -> Self {
        let r = Matrix3::from_rows(&board.to_robot.rotation.map(nalgebra::RowVector3::from));
        let t = board.to_robot.translation_mm;
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        BoardGeometry {
            squares_x: board.squares_x,
            squares_y: board.squares_y,
            square_mm: board.square_mm,
            to_robot: Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), rotation),
        }
    }

    /// Inner corners per row and per column, as OpenCV's pattern size (9 x 5 here).
    pub fn inner_corners_per_row(&self) -> (u32, u32) {
        (self.squares_x - 1, self.squares_y - 1)
    }

    /// The outer squares extend one square beyond the inner corners on each side: the board's
    /// extent in board coordinates, `(x_min, x_max, y_min, y_max)` in mm.
    pub fn outer_extent_mm(&self) -> (f64, f64, f64, f64) {
        let s = self.square_mm;
        (
            -s,
            f64::from(self.squares_x - 1) * s,
            -s,
            f64::from(self.squares_y - 1) * s,
        )
    }

    /// Inner corners in the robot frame, row by row (board y), along board x within a row.
    pub fn inner_corners_robot(&self) -> Vec<Point3<f64>> {
        let (nx, ny) = self.inner_corners_per_row();
        let s = self.square_mm;
        (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| self.to_robot * Point3::new(f64::from(i) * s, f64::from(j) * s, 0.0))
            .collect()
    }

    /// The four outer corners of the board in the robot frame.
    pub fn outer_corners_robot(&self) -> [Point3<f64>; 4] {
        let (x0, x1, y0, y1) = self.outer_extent_mm();
        [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            .map(|(x, y)| self.to_robot * Point3::new(x, y, 0.0))
    }

    /// Robot-frame centre of the board (of its outer extent).
    pub fn centre_robot(&self) -> Point3<f64> {
        let (x0, x1, y0, y1) = self.outer_extent_mm();
        self.to_robot * Point3::new((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0)
    }

    /// Whether a board-frame point lies on the board.
    pub fn contains_board_xy(&self, x_mm: f64, y_mm: f64) -> bool {
        let (x0, x1, y0, y1) = self.outer_extent_mm();
        (x0..=x1).contains(&x_mm) && (y0..=y1).contains(&y_mm)
    }

    /// Square containing board point (x, y) is dark when its indices sum to an even number.
    pub fn is_dark(&self, x_mm: f64, y_mm: f64) -> bool {
        let i = (x_mm / self.square_mm).floor() as i64;
        let j = (y_mm / self.square_mm).floor() as i64;
        (i + j).rem_euclid(2) == 0
    }
}
