//! `[workspace]`: how the board is registered in a frame (the checkerboard's inner corners or
//! ArUco markers printed on the paper margin) and where the markers are, with validation.

use super::Config;
use super::check::{Checker, Problem};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Workspace {
    /// How the board pose is found in a frame.
    pub method: RegistrationMethod,
    pub aruco: Aruco,
}

/// `[workspace] method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RegistrationMethod {
    /// The checkerboard's inner corners (occlusion-tolerant tracking, `[vision.registration]`).
    Checkerboard,
    /// The corners of the ArUco markers on the paper margin (`[workspace.aruco]`).
    Aruco,
}

impl RegistrationMethod {
    pub fn name(self) -> &'static str {
        match self {
            RegistrationMethod::Checkerboard => "checkerboard",
            RegistrationMethod::Aruco => "aruco",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Aruco {
    /// OpenCV's predefined dictionary the markers come from.
    pub dictionary: MarkerDictionary,
    /// Printed side of every marker, its black border included, mm.
    pub marker_size_mm: f64,
    /// cornerSubPix half window for the marker corners, px.
    pub subpix_window_px: u32,
    /// Fewer markers found than this: the frame's pose is not trusted, count.
    pub min_markers: u32,
    /// Where each marker is printed.
    pub markers: Vec<MarkerPlace>,
}

/// One printed marker: its id and the centre of its square in the board frame. The marker is
/// printed upright in the board frame: its image x runs along board +x, its image y along
/// board +y (so its first corner, OpenCV's top-left, is the one at the smallest x and y).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerPlace {
    pub id: u32,
    pub centre_mm: [f64; 2],
}

/// The predefined dictionaries (`cv::aruco::DICT_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
pub enum MarkerDictionary {
    #[serde(rename = "4x4_50")]
    Dict4x4_50,
    #[serde(rename = "4x4_100")]
    Dict4x4_100,
    #[serde(rename = "4x4_250")]
    Dict4x4_250,
    #[serde(rename = "4x4_1000")]
    Dict4x4_1000,
    #[serde(rename = "5x5_50")]
    Dict5x5_50,
    #[serde(rename = "5x5_100")]
    Dict5x5_100,
    #[serde(rename = "5x5_250")]
    Dict5x5_250,
    #[serde(rename = "5x5_1000")]
    Dict5x5_1000,
    #[serde(rename = "6x6_50")]
    Dict6x6_50,
    #[serde(rename = "6x6_100")]
    Dict6x6_100,
    #[serde(rename = "6x6_250")]
    Dict6x6_250,
    #[serde(rename = "6x6_1000")]
    Dict6x6_1000,
}

impl MarkerDictionary {
    /// OpenCV's `PREDEFINED_DICTIONARY_NAME` value.
    pub fn opencv_id(self) -> i32 {
        self as i32
    }

    /// Data bits per side (the black border adds one cell on each side).
    pub fn bits(self) -> u32 {
        4 + (self as u32) / 4
    }

    /// Markers in the dictionary: ids 0..count.
    pub fn count(self) -> u32 {
        match (self as u32) % 4 {
            0 => 50,
            1 => 100,
            2 => 250,
            _ => 1000,
        }
    }

    /// Cells per side of a printed marker, border included.
    pub fn cells(self) -> u32 {
        self.bits() + 2
    }
}

/// Six 11 mm markers of DICT_4X4_50 in the shipped 15 mm paper margin, each beside a light
/// edge square (a dark square that close would merge with its border).
impl Default for Workspace {
    fn default() -> Self {
        let at = |id, x, y| MarkerPlace {
            id,
            centre_mm: [x, y],
        };
        Workspace {
            method: RegistrationMethod::Checkerboard,
            aruco: Aruco {
                dictionary: MarkerDictionary::Dict4x4_50,
                marker_size_mm: 11.0,
                subpix_window_px: 3,
                min_markers: 3,
                markers: vec![
                    at(0, 11.5, -30.5),
                    at(1, 103.5, -30.5),
                    at(2, 195.5, -30.5),
                    at(3, -11.5, 122.5),
                    at(4, 80.5, 122.5),
                    at(5, 172.5, 122.5),
                ],
            },
        }
    }
}

/// A marker's square grown by `grow_mm`, board frame: (x0, x1, y0, y1).
fn extent(m: &MarkerPlace, size_mm: f64, grow_mm: f64) -> (f64, f64, f64, f64) {
    let h = size_mm / 2.0 + grow_mm;
    let [x, y] = m.centre_mm;
    (x - h, x + h, y - h, y + h)
}

fn overlap(a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)) -> bool {
    a.0 < b.1 && b.0 < a.1 && a.2 < b.3 && b.2 < a.3
}

/// Problems of the `[workspace]` section (and of markers the simulator prints).
pub fn validate(config: &Config) -> Vec<Problem> {
    let w = &config.workspace;
    let a = &w.aruco;
    let mut c = Checker::default();
    let size = a.marker_size_mm;
    let size_ok = size.is_finite() && (3.0..=300.0).contains(&size);
    if !size_ok {
        c.fail(
            "workspace.aruco.marker_size_mm",
            format!("{size} is outside the allowed range 3..300 mm"),
        );
    }
    if !(1..=15).contains(&a.subpix_window_px) {
        c.fail(
            "workspace.aruco.subpix_window_px",
            format!(
                "{} is outside the allowed range 1..15 px",
                a.subpix_window_px
            ),
        );
    }
    let n = a.markers.len() as u32;
    if a.min_markers < 1 || a.min_markers > n.max(1) {
        c.fail(
            "workspace.aruco.min_markers",
            format!(
                "{} is outside the allowed range 1..{} markers (the markers listed)",
                a.min_markers,
                n.max(1)
            ),
        );
    }
    if w.method == RegistrationMethod::Aruco && a.markers.is_empty() {
        c.fail(
            "workspace.aruco.markers",
            "method = \"aruco\" needs at least one marker in workspace.aruco.markers",
        );
    }
    // One cell of white around each marker keeps its border a closed dark quad.
    let quiet = size / f64::from(a.dictionary.cells());
    let b = &config.board;
    let s = b.square_mm;
    let squares = (
        -s,
        f64::from(b.squares_x.saturating_sub(1)) * s,
        -s,
        f64::from(b.squares_y.saturating_sub(1)) * s,
    );
    let printed = config.sim.as_ref().filter(|sim| sim.render.markers);
    for (i, m) in a.markers.iter().enumerate() {
        let path = format!("workspace.aruco.markers[{i}]");
        if m.id >= a.dictionary.count() {
            c.fail(
                format!("{path}.id"),
                format!(
                    "{} is not in the dictionary: use 0..{}",
                    m.id,
                    a.dictionary.count() - 1
                ),
            );
        }
        if let Some(j) = a.markers.iter().take(i).position(|o| o.id == m.id) {
            c.fail(
                format!("{path}.id"),
                format!("{} is already used by workspace.aruco.markers[{j}]", m.id),
            );
        }
        if !m
            .centre_mm
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 2000.0)
        {
            c.fail(
                format!("{path}.centre_mm"),
                "must be finite board coordinates within 2000 mm",
            );
            continue;
        }
        if !size_ok {
            continue;
        }
        if overlap(extent(m, size, quiet), squares) {
            c.fail(
                format!("{path}.centre_mm"),
                format!(
                    "the marker and its {quiet:.1} mm white border reach onto the squares: \
                     put it on the paper margin, at least {:.1} mm from the squares' edge",
                    size / 2.0 + quiet
                ),
            );
        }
        if let Some(j) = a
            .markers
            .iter()
            .take(i)
            .position(|o| overlap(extent(m, size, quiet), extent(o, size, 0.0)))
        {
            c.fail(
                format!("{path}.centre_mm"),
                format!("the marker and its white border overlap workspace.aruco.markers[{j}]"),
            );
        }
        if let Some(sim) = printed {
            let p = sim.render.paper_margin_mm;
            let (x0, x1, y0, y1) = extent(m, size, quiet);
            if x0 < squares.0 - p || x1 > squares.1 + p || y0 < squares.2 - p || y1 > squares.3 + p
            {
                c.fail(
                    format!("{path}.centre_mm"),
                    format!(
                        "sim.render.markers prints it, but the marker and its {quiet:.1} mm \
                         white border do not fit on the paper (sim.render.paper_margin_mm = {p} mm)"
                    ),
                );
            }
        }
    }
    if w.method == RegistrationMethod::Aruco
        && config.backend == super::Backend::Sim
        && printed.is_none()
    {
        c.fail(
            "workspace.method",
            "\"aruco\" on the simulator needs the markers printed: set sim.render.markers = true",
        );
    }
    c.into_problems()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_the_shipped_section_and_it_fits_the_shipped_paper() {
        let mut config = crate::config::shipped();
        assert_eq!(config.workspace, Workspace::default());
        assert!(validate(&config).is_empty());
        if let Some(sim) = config.sim.as_mut() {
            sim.render.markers = true;
        }
        config.workspace.method = RegistrationMethod::Aruco;
        assert!(validate(&config).is_empty(), "{:?}", validate(&config));
    }

    #[test]
    fn dictionaries_map_to_opencv() {
        assert_eq!(MarkerDictionary::Dict4x4_50.opencv_id(), 0);
        assert_eq!(MarkerDictionary::Dict5x5_250.opencv_id(), 6);
        assert_eq!(MarkerDictionary::Dict6x6_1000.bits(), 6);
        assert_eq!(MarkerDictionary::Dict5x5_100.count(), 100);
        assert_eq!(MarkerDictionary::Dict4x4_50.cells(), 6);
    }

    #[test]
    fn a_marker_on_the_squares_or_off_the_paper_or_twice_is_named() {
        let mut config = crate::config::shipped();
        if let Some(sim) = config.sim.as_mut() {
            sim.render.markers = true;
        }
        let m = &mut config.workspace.aruco.markers;
        m[1].centre_mm = [103.5, -20.0];
        m[2].id = 0;
        m[3].centre_mm = [-11.5, 140.0];
        m[4].id = 50;
        let paths: Vec<String> = validate(&config).into_iter().map(|p| p.path).collect();
        assert_eq!(
            paths,
            [
                "workspace.aruco.markers[1].centre_mm",
                "workspace.aruco.markers[2].id",
                "workspace.aruco.markers[3].centre_mm",
                "workspace.aruco.markers[4].id",
            ]
        );
    }
}
