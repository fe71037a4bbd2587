//! ArUco markers on the board's paper margin (`[workspace.aruco]`): detection with sub-pixel
//! corners, and each marker's four corners in the board frame for PnP.

use super::VisionError;
use crate::config::Aruco;
use nalgebra::Point3;
use opencv::core::{Mat, Point2f, Ptr, Vector};
use opencv::prelude::*;

/// cornerSubPix stopping rule for the marker corners: iterations and accuracy, px.
const SUBPIX_ITERATIONS: i32 = 40;
const SUBPIX_ACCURACY_PX: f64 = 0.01;

/// One marker found in a frame: its id and its corners in OpenCV's order (the marker's
/// top-left, top-right, bottom-right, bottom-left), distorted pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundMarker {
    pub id: u32,
    pub corners_px: [[f64; 2]; 4],
}

/// The printed layout and an OpenCV detector for it.
pub struct MarkerLayout {
    dictionary: Ptr<opencv::aruco::Dictionary>,
    parameters: Ptr<opencv::aruco::DetectorParameters>,
    /// Per layout marker: its id and its four corners in the board frame, mm.
    markers: Vec<(u32, [Point3<f64>; 4])>,
}

impl MarkerLayout {
    pub fn new(a: &Aruco) -> Result<Self, VisionError> {
        let dictionary = opencv::aruco::get_predefined_dictionary_i32(a.dictionary.opencv_id())?;
        let mut parameters = opencv::aruco::DetectorParameters::create()?;
        parameters.set_corner_refinement_method(opencv::aruco::CORNER_REFINE_SUBPIX);
        parameters.set_corner_refinement_win_size(a.subpix_window_px as i32);
        parameters.set_corner_refinement_max_iterations(SUBPIX_ITERATIONS);
        parameters.set_corner_refinement_min_accuracy(SUBPIX_ACCURACY_PX);
        let h = a.marker_size_mm / 2.0;
        let markers = a
            .markers
            .iter()
            .map(|m| {
                let [x, y] = m.centre_mm;
                // Upright in the board frame: image x along board +x, image y along +y.
                let corners = [(-h, -h), (h, -h), (h, h), (-h, h)]
                    .map(|(dx, dy)| Point3::new(x + dx, y + dy, 0.0));
                (m.id, corners)
            })
            .collect();
        Ok(MarkerLayout {
            dictionary,
            parameters,
            markers,
        })
    }

    /// Markers in the layout.
    pub fn len(&self) -> usize {
        self.markers.len()
    }

    pub fn is_empty(&self) -> bool {
        self.markers.is_empty()
    }

    /// The board-frame corners of layout marker `id`.
    pub fn corners_of(&self, id: u32) -> Option<[Point3<f64>; 4]> {
        self.markers.iter().find(|(i, _)| *i == id).map(|(_, c)| *c)
    }

    /// Every layout marker found in `gray` (each id once: a second sighting of an id is
    /// ambiguous and dropped with the first).
    pub fn detect(&self, gray: &Mat) -> Result<Vec<FoundMarker>, VisionError> {
        let mut corners = Vector::<Vector<Point2f>>::new();
        let mut ids = Vector::<i32>::new();
        let mut rejected = Vector::<Vector<Point2f>>::new();
        opencv::aruco::detect_markers(
            gray,
            &self.dictionary,
            &mut corners,
            &mut ids,
            &self.parameters,
            &mut rejected,
        )?;
        let mut found: Vec<FoundMarker> = Vec::new();
        let mut twice: Vec<u32> = Vec::new();
        for (id, quad) in ids.iter().zip(corners.iter()) {
            let Ok(id) = u32::try_from(id) else { continue };
            if self.corners_of(id).is_none() || quad.len() != 4 {
                continue;
            }
            if found.iter().any(|f| f.id == id) {
                twice.push(id);
                continue;
            }
            let mut px = [[0.0; 2]; 4];
            for (slot, p) in px.iter_mut().zip(quad.iter()) {
                *slot = [f64::from(p.x), f64::from(p.y)];
            }
            found.push(FoundMarker { id, corners_px: px });
        }
        found.retain(|f| !twice.contains(&f.id));
        found.sort_by_key(|f| f.id);
        Ok(found)
    }
}
