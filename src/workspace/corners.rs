//! The board's corners in the order everything counts them: the inner corners row-major
//! (along board x within a row, rows along y), which diagonal of each is dark, the corners of
//! dark squares on the rim, and the four orderings OpenCV may return the grid in.

use super::board::BoardGeometry;
use nalgebra::Point3;

/// A point of the board the image shows as a corner: an inner corner (a saddle: two dark
/// quadrants on one diagonal) or a corner of a dark square on the board's outer edge (an
/// L: one dark quadrant, the others light squares or paper).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feature {
    /// Board frame, mm.
    pub at: Point3<f64>,
    /// Which quadrants around it are dark: (+x+y, -x-y, +x-y, -x+y).
    pub dark: [bool; 4],
}

impl BoardGeometry {
    pub fn corner_count(&self) -> usize {
        (self.cols() * self.rows()) as usize
    }

    /// Inner corner `k` in the board frame.
    pub fn corner(&self, k: usize) -> Point3<f64> {
        let cols = self.cols().max(1) as usize;
        let (i, j) = (k % cols, k / cols);
        Point3::new(i as f64 * self.square_mm, j as f64 * self.square_mm, 0.0)
    }

    /// Every inner corner in the board frame.
    pub fn corners(&self) -> Vec<Point3<f64>> {
        (0..self.corner_count()).map(|k| self.corner(k)).collect()
    }

    /// Every inner corner in the robot frame.
    pub fn inner_corners_robot(&self) -> Vec<Point3<f64>> {
        self.corners().iter().map(|c| self.to_robot * c).collect()
    }

    /// Whether the square on the (+x, +y) diagonal of corner `k` is dark (then so is the
    /// (-x, -y) one; the other diagonal is light).
    pub fn plus_diagonal_dark(&self, k: usize) -> bool {
        let cols = self.cols().max(1) as usize;
        (k % cols + k / cols).is_multiple_of(2)
    }

    /// Every corner the image can show: the inner corners first, in [`Self::corner`]'s order
    /// (so an inner corner's id is its feature id), then the corners of dark squares on the
    /// outer edge, which a board crowded with cubes still shows at its rim.
    pub fn features(&self) -> Vec<Feature> {
        let s = self.square_mm;
        // The corner at lattice point (i, j) (board point (i s, j s)) touches squares
        // (i + 1, j + 1) (+x+y), (i, j) (-x-y), (i + 1, j) (+x-y) and (i, j + 1) (-x+y).
        let at = |i: i64, j: i64| Feature {
            at: Point3::new(i as f64 * s, j as f64 * s, 0.0),
            dark: [
                self.square_dark(i + 1, j + 1),
                self.square_dark(i, j),
                self.square_dark(i + 1, j),
                self.square_dark(i, j + 1),
            ],
        };
        let (c, r) = (i64::from(self.cols()), i64::from(self.rows()));
        let mut out: Vec<Feature> = (0..r)
            .flat_map(|j| (0..c).map(move |i| (i, j)))
            .map(|(i, j)| at(i, j))
            .collect();
        let rim = (-1..=c)
            .flat_map(|i| [(i, -1), (i, r)])
            .chain((0..r).flat_map(|j| [(-1, j), (c, j)]));
        out.extend(
            rim.map(|(i, j)| at(i, j))
                .filter(|f| f.dark.iter().filter(|d| **d).count() == 1),
        );
        out
    }

    /// The four orderings OpenCV may return the grid in, as index maps into
    /// [`Self::corners`]: as is, reversed, mirrored along x, mirrored along y.
    pub fn orderings(&self) -> [Vec<usize>; 4] {
        let (c, r) = (self.cols() as usize, self.rows() as usize);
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

    fn shipped() -> BoardGeometry {
        BoardGeometry::from_config(&crate::config::shipped().board)
    }

    #[test]
    fn corners_run_along_x_then_y_and_polarity_alternates() {
        let b = shipped();
        assert_eq!((b.cols(), b.rows(), b.corner_count()), (9, 5, 45));
        assert_eq!(b.corner(10), Point3::new(23.0, 23.0, 0.0));
        assert!(b.plus_diagonal_dark(0) && !b.plus_diagonal_dark(1) && b.plus_diagonal_dark(10));
        let o = b.orderings();
        assert_eq!(o[1][0], 44);
        assert_eq!(o[2][0], 8);
        assert_eq!(o[3][0], 36);
        let robot = b.inner_corners_robot();
        assert_eq!(robot[10], b.to_robot * b.corner(10));
    }

    #[test]
    fn features_are_the_inner_corners_then_the_rim_corners_of_dark_squares() {
        let b = shipped();
        let f = b.features();
        for (k, c) in b.corners().iter().enumerate() {
            assert_eq!(f[k].at, *c);
            let d = b.plus_diagonal_dark(k);
            assert_eq!(f[k].dark, [d, d, !d, !d], "corner {k}");
        }
        let rim = &f[b.corner_count()..];
        // 10 x 6 squares: 2 (10 + 6) - 2 = 30 rim points (the two outer corners of light
        // corner squares show nothing), each with exactly one dark quadrant.
        assert_eq!(rim.len(), 30);
        assert!(
            rim.iter()
                .all(|r| r.dark.iter().filter(|d| **d).count() == 1)
        );
        // The board's -x-y outer corner is square (0, 0)'s, dark, to its +x+y.
        let outer = rim
            .iter()
            .find(|r| r.at == Point3::new(-23.0, -23.0, 0.0))
            .unwrap();
        assert_eq!(outer.dark, [true, false, false, false]);
    }
}
