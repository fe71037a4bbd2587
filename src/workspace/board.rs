//! The checkerboard workspace, from `[board]`: its squares and edges in the board frame and
//! where it lies in the robot frame. The simulator paints it, the vision registers it and the
//! console's map draws it from this one description.

use crate::config::Board;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, RowVector3, Translation3, UnitQuaternion};

/// Board frame: origin at the first inner corner, x along the long side, z = x cross y into
/// the table (so robot z = -board z for the shipped placement; the camera is at negative z).
/// Squares are numbered from 0 at the board's -x-y corner: square (a, b) spans
/// x in [(a - 1) s, a s] and y in [(b - 1) s, b s], and square (0, 0) is dark.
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
        let r = Matrix3::from_rows(&board.to_robot.rotation.map(RowVector3::from));
        let [tx, ty, tz] = board.to_robot.translation_mm;
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        BoardGeometry {
            squares_x: board.squares_x,
            squares_y: board.squares_y,
            square_mm: board.square_mm,
            to_robot: Isometry3::from_parts(Translation3::new(tx, ty, tz), rotation),
        }
    }

    /// Inner corners per row (along x): OpenCV's pattern width (9 for 10 squares).
    pub fn cols(&self) -> u32 {
        self.squares_x.saturating_sub(1)
    }

    /// Inner corners per column (along y): OpenCV's pattern height.
    pub fn rows(&self) -> u32 {
        self.squares_y.saturating_sub(1)
    }

    /// Inner corners per row and per column, as OpenCV's pattern size (9 x 5 here).
    pub fn inner_corners_per_row(&self) -> (u32, u32) {
        (self.cols(), self.rows())
    }

    /// The outer squares extend one square beyond the inner corners on each side: the board's
    /// extent in board coordinates, `(x_min, x_max, y_min, y_max)` in mm.
    pub fn outer_extent_mm(&self) -> (f64, f64, f64, f64) {
        let s = self.square_mm;
        (
            -s,
            f64::from(self.cols()) * s,
            -s,
            f64::from(self.rows()) * s,
        )
    }

    /// Whether a board-frame point lies on the squares (edges included).
    pub fn contains_board_xy(&self, x_mm: f64, y_mm: f64) -> bool {
        let (x0, x1, y0, y1) = self.outer_extent_mm();
        (x0..=x1).contains(&x_mm) && (y0..=y1).contains(&y_mm)
    }

    /// The squares' outline grown by `margin_mm`, board frame, corners in order from -x-y
    /// along +x: (-x-y), (+x-y), (+x+y), (-x+y).
    pub fn outline(&self, margin_mm: f64) -> [Point3<f64>; 4] {
        let (x0, x1, y0, y1) = self.outer_extent_mm();
        let (x0, x1, y0, y1) = (
            x0 - margin_mm,
            x1 + margin_mm,
            y0 - margin_mm,
            y1 + margin_mm,
        );
        [(x0, y0), (x1, y0), (x1, y1), (x0, y1)].map(|(x, y)| Point3::new(x, y, 0.0))
    }

    /// The four outer corners of the board in the robot frame, in [`Self::outline`]'s order.
    pub fn outer_corners_robot(&self) -> [Point3<f64>; 4] {
        self.outline(0.0).map(|p| self.to_robot * p)
    }

    /// Robot-frame centre of the board (of its outer extent).
    pub fn centre_robot(&self) -> Point3<f64> {
        let (x0, x1, y0, y1) = self.outer_extent_mm();
        self.to_robot * Point3::new((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0)
    }

    /// Whether square (a, b) is dark (numbered as on [`BoardGeometry`]); outside the board:
    /// paper, light.
    pub fn square_dark(&self, a: i64, b: i64) -> bool {
        let (nx, ny) = (i64::from(self.squares_x), i64::from(self.squares_y));
        (0..nx).contains(&a) && (0..ny).contains(&b) && (a + b).rem_euclid(2) == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extent_is_one_square_beyond_the_inner_corners_and_the_corner_square_is_dark() {
        let board = BoardGeometry::from_config(&crate::config::shipped().board);
        let s = board.square_mm;
        assert_eq!(board.inner_corners_per_row(), (9, 5));
        assert_eq!(board.outer_extent_mm(), (-s, 9.0 * s, -s, 5.0 * s));
        assert!(board.contains_board_xy(-s, 5.0 * s) && !board.contains_board_xy(-s - 0.1, 0.0));
        assert!(board.square_dark(0, 0) && !board.square_dark(1, 0) && board.square_dark(9, 5));
        assert!(!board.square_dark(-1, -1) && !board.square_dark(10, 0));
        let [a, b, c, d] = board.outline(1.0);
        assert_eq!(
            (a.x, a.y, c.x, c.y),
            (-s - 1.0, -s - 1.0, 9.0 * s + 1.0, 5.0 * s + 1.0)
        );
        assert_eq!((b.x, b.y, d.x, d.y), (c.x, a.y, a.x, c.y));
        // The outline's corners in the robot frame are the robot's view of the board.
        for (robot, board_pt) in board.outer_corners_robot().iter().zip(board.outline(0.0)) {
            assert_eq!(*robot, board.to_robot * board_pt);
        }
    }

    #[test]
    fn a_board_of_no_squares_has_no_corners_rather_than_wrapping() {
        let mut config = crate::config::shipped().board;
        config.squares_x = 0;
        let board = BoardGeometry::from_config(&config);
        assert_eq!(board.cols(), 0);
        assert_eq!(board.outer_extent_mm().1, 0.0);
    }
}
