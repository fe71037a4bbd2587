//! ArUco markers printed on the board's paper margin (`[workspace.aruco]`, when
//! `sim.render.markers`): their cells from OpenCV's dictionary, painted box-filtered against
//! each pixel's footprint like the squares, so their corners land where the layout says.

use crate::config::Config;
use opencv::core::Mat;
use opencv::prelude::*;

/// One printed marker in the board frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PrintedMarker {
    /// Corner at the smallest board x and y (the marker's top-left), mm.
    pub x0_mm: f32,
    pub y0_mm: f32,
    /// Side of one cell, mm.
    pub cell_mm: f32,
    /// Cells per side, the black border included.
    pub cells: usize,
    /// Row-major (along board x within a row, rows along board y): true where black.
    pub dark: Vec<bool>,
}

/// The markers the simulator prints (none unless `sim.render.markers`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MarkerSheet {
    pub markers: Vec<PrintedMarker>,
}

impl MarkerSheet {
    /// The markers of `[workspace.aruco]` when the simulator prints them.
    pub fn from_config(config: &Config) -> Result<MarkerSheet, opencv::Error> {
        if !config.sim.as_ref().is_some_and(|s| s.render.markers) {
            return Ok(MarkerSheet::default());
        }
        let a = &config.workspace.aruco;
        let dictionary = opencv::aruco::get_predefined_dictionary_i32(a.dictionary.opencv_id())?;
        let cells = a.dictionary.cells() as usize;
        let size = a.marker_size_mm as f32;
        let mut markers = Vec::new();
        for m in &a.markers {
            let mut img = Mat::default();
            opencv::aruco::draw_marker(&dictionary, m.id as i32, cells as i32, &mut img, 1)?;
            let mut dark = Vec::with_capacity(cells * cells);
            for r in 0..cells as i32 {
                for c in 0..cells as i32 {
                    dark.push(*img.at_2d::<u8>(r, c)? < 128);
                }
            }
            markers.push(PrintedMarker {
                x0_mm: m.centre_mm[0] as f32 - size / 2.0,
                y0_mm: m.centre_mm[1] as f32 - size / 2.0,
                cell_mm: size / cells as f32,
                cells,
                dark,
            });
        }
        Ok(MarkerSheet { markers })
    }

    /// Share of a pixel's footprint (centred at board point `bx`, `by`, `fx` by `fy` mm) that
    /// is black marker ink; `None` when the footprint touches no marker.
    #[inline]
    pub fn dark_share(&self, bx: f32, by: f32, fx: f32, fy: f32) -> Option<f32> {
        let (hx, hy) = (fx / 2.0, fy / 2.0);
        self.markers.iter().find_map(|m| {
            let side = m.cell_mm * m.cells as f32;
            let (u0, u1) = (
                (bx - hx - m.x0_mm) / m.cell_mm,
                (bx + hx - m.x0_mm) / m.cell_mm,
            );
            let (v0, v1) = (
                (by - hy - m.y0_mm) / m.cell_mm,
                (by + hy - m.y0_mm) / m.cell_mm,
            );
            let n = m.cells as f32;
            if u1 <= 0.0 || v1 <= 0.0 || u0 >= n || v0 >= n || side <= 0.0 {
                return None;
            }
            // Area-weighted over the cells the footprint overlaps (outside the marker: white).
            let mut ink = 0.0;
            let (c0, c1) = (u0.max(0.0) as usize, (u1.min(n - 1e-4)) as usize);
            let (r0, r1) = (v0.max(0.0) as usize, (v1.min(n - 1e-4)) as usize);
            for r in r0..=r1.min(m.cells - 1) {
                let dv = (v1.min(r as f32 + 1.0) - v0.max(r as f32)).max(0.0);
                for c in c0..=c1.min(m.cells - 1) {
                    if m.dark.get(r * m.cells + c).copied().unwrap_or(false) {
                        let du = (u1.min(c as f32 + 1.0) - u0.max(c as f32)).max(0.0);
                        ink += du * dv;
                    }
                }
            }
            Some((ink / ((u1 - u0) * (v1 - v0)).max(1e-9)).clamp(0.0, 1.0))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn printed() -> MarkerSheet {
        let mut config = crate::config::shipped();
        if let Some(sim) = config.sim.as_mut() {
            sim.render.markers = true;
        }
        MarkerSheet::from_config(&config).unwrap()
    }

    #[test]
    fn markers_have_a_black_border_and_follow_the_layout() {
        let sheet = printed();
        assert_eq!(sheet.markers.len(), 6);
        let m = &sheet.markers[0];
        assert_eq!(m.cells, 6);
        assert!((m.x0_mm - 6.0).abs() < 1e-4 && (m.y0_mm + 36.0).abs() < 1e-4);
        for k in 0..6 {
            assert!(m.dark[k] && m.dark[30 + k] && m.dark[6 * k] && m.dark[6 * k + 5]);
        }
        // Some data cell is white (DICT_4X4_50 id 0 is not all black).
        assert!(m.dark.iter().any(|d| !d));
        assert!(
            MarkerSheet::from_config(&crate::config::shipped())
                .unwrap()
                .markers
                .is_empty()
        );
    }

    #[test]
    fn the_footprint_is_box_filtered_across_the_border_edge() {
        let sheet = printed();
        let m = &sheet.markers[0];
        // A footprint half over the left border edge: half ink.
        let y = m.y0_mm + 2.5 * m.cell_mm;
        let half = sheet.dark_share(m.x0_mm, y, 0.5, 0.5).unwrap();
        assert!((half - 0.5).abs() < 1e-3, "{half}");
        assert_eq!(
            sheet.dark_share(m.x0_mm + 0.3 * m.cell_mm, y, 0.2, 0.2),
            Some(1.0)
        );
        assert_eq!(sheet.dark_share(m.x0_mm - 1.0, y, 0.5, 0.5), None);
    }
}
