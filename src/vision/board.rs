//! The workspace board as the vision sees it: inner corners in the board frame (origin at the
//! first inner corner, x along the long side), which diagonal of each corner is dark, and the
//! outline used for the workspace mask.

use crate::config::Board;
use nalgebra::Point3;

#[derive(Debug, Clone, PartialEq)]
pub struct BoardModel {
    /// Inner corners per row (along x) and per column (along y): OpenCV's pattern size.
    pub cols: u32,
    pub rows: u32,
    pub square_mm: f64,
}

impl BoardModel {
    pub fn from_config(board: &Board) -> Self {
        BoardModel {
            cols: board.squares_x.saturating_sub(1),
            rows: board.squares_y.saturating_sub(1),
            square_mm: board.square_mm,
        }
    }

    pub fn corner_count(&self) -> usize {
        (self.cols * self.rows) as usize
    }

    /// Inner corner `k` (row-major: along x within a row, rows along y) in the board frame.
    pub fn corner(&self, k: usize) -> Point3<f64> {
        let cols = self.cols.max(1) as usize;
        let (i, j) = (k % cols, k / cols);
        Point3::new(i as f64 * self.square_mm, j as f64 * self.square_mm, 0.0)
    }

    pub fn corners(&self) -> Vec<Point3<f64>> {
        (0..self.corner_count()).map(|k| self.corner(k)).collect()
    }

    /// Whether the square on the (+x, +y) diagonal of corner `k` is dark (then so is the
    /// (-x, -y) one; the other diagonal is light). The square with indices (i, j) is dark when
    /// i + j is even, as printed (and as the simulator draws it).
    pub fn plus_diagonal_dark(&self, k: usize) -> bool {
        let cols = self.cols.max(1) as usize;
        (k % cols + k / cols).is_multiple_of(2)
    }

    /// Outline of the squares grown by `margin_mm`, corners in order, board frame.
    pub fn outline(&self, margin_mm: f64) -> [Point3<f64>; 4] {
        let s = self.square_mm;
        let (x0, x1) = (-s - margin_mm, f64::from(self.cols) * s + margin_mm);
        let (y0, y1) = (-s - margin_mm, f64::from(self.rows) * s + margin_mm);
        [(x0, y0), (x1, y0), (x1, y1), (x0, y1)].map(|(x, y)| Point3::new(x, y, 0.0))
    }

    /// The four orderings OpenCV may return the grid in, as index maps into
    /// [`BoardModel::corners`]: as is, reversed, mirrored along x, mirrored along y.
    pub fn orderings(&self) -> [Vec<usize>; 4] {
        let (c, r) = (self.cols as usize, self.rows as usize);
        let idx = move |i: usize, j: usize| j * c + i;
        let all = move |f: &dyn Fn(usize, usize) -> usize| -> Vec<usize> {
            (0..r)
                .flat_map(|j| (0..c).map(move |i| (i, j)))
                .map(|(i, j)| f(i, j))
                .collect()
        };
        [
            all(&|i, j| idx(i, j)),
            all(&|i, j| idx(c - 1 - i, r - 1 - j)),
            all(&|i, j| idx(c - 1 - i, j)),
            all(&|i, j| idx(i, r - 1 - j)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_run_along_x_then_y_and_polarity_alternates() {
        let b = BoardModel::from_config(&crate::config::shipped().board);
        assert_eq!((b.cols, b.rows, b.corner_count()), (9, 5, 45));
        assert_eq!(b.corner(10), Point3::new(23.0, 23.0, 0.0));
        assert!(b.plus_diagonal_dark(0) && !b.plus_diagonal_dark(1) && b.plus_diagonal_dark(10));
        let o = b.orderings();
        assert_eq!(o[1][0], 44);
        assert_eq!(o[2][0], 8);
        assert_eq!(o[3][0], 36);
    }
}
