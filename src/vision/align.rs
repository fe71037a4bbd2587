//! The visual servo's eyes at the approach point: where the target cube appears when the open
//! jaws are exactly over it ([`JawView::cube_ahead`]: the camera mount, the wrist roll and the
//! jaws, not FK, which is what is wrong), where its colour blob is in the frame, and the shift
//! of the target on the board (robot x, y, mm) that explains the difference at the cube's known
//! depth (`pick.approach_mm` beyond the jaw centre).
//!
//! The maths ([`prediction`], [`shift_for`]) is pure; [`Aligner::measure`] adds the image.

use super::VisionError;
use super::jaw_view::{JawView, Outline, bounds};
use super::region_labels::{RegionLabeller, padded_rect};
use crate::config::{Config, VisualServo};
use crate::joint::ArmJointsDeg;
use opencv::core::{Mat, Rect};
use opencv::prelude::*;

/// Gauss-Newton rounds of [`shift_for`]; the projection is nearly linear over a few cm, so
/// two settle it to far under a micrometre.
const SOLVE_ROUNDS: usize = 6;
/// Step of the numeric Jacobian, mm.
const JACOBIAN_STEP_MM: f64 = 0.5;

/// Where the cube is expected in the image.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub outline: Outline,
    /// The outline's area centroid, px.
    pub centre_px: [f64; 2],
    pub area_px: f64,
}

/// The area and area centroid of a convex outline (its vertex mean when it has no area).
pub fn area_centroid(outline: &Outline) -> (f64, [f64; 2]) {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for (p, q) in outline.iter().zip(outline.iter().cycle().skip(1)) {
        let cross = p[0] * q[1] - q[0] * p[1];
        a += cross;
        cx += (p[0] + q[0]) * cross;
        cy += (p[1] + q[1]) * cross;
    }
    if a.abs() < 1e-9 {
        let n = outline.len().max(1) as f64;
        let (sx, sy) = outline
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
        return (0.0, [sx / n, sy / n]);
    }
    (a.abs() / 2.0, [cx / (3.0 * a), cy / (3.0 * a)])
}

/// The cube at `in_jaws_mm` in the jaw frame at `q`, moved `shift_mm` on the board, as the
/// camera sees it; `None` when it is behind the camera.
pub fn prediction(
    view: &JawView,
    q: &ArmJointsDeg,
    in_jaws_mm: [f64; 3],
    shift_mm: [f64; 2],
    yaw_deg: f64,
) -> Option<Prediction> {
    let outline = view.cube_ahead(q, in_jaws_mm, shift_mm, yaw_deg)?;
    let (area_px, centre_px) = area_centroid(&outline);
    Some(Prediction {
        outline,
        centre_px,
        area_px,
    })
}

/// The shift of the cube on the board (robot x, y, mm) that puts its expected centre on
/// `seen_px`: Gauss-Newton on the projection, so the depth and the tilt of the view are
/// those of the geometry, not a small-angle guess. `None` when the view cannot tell (the cube
/// behind the camera or the Jacobian singular).
pub fn shift_for(
    view: &JawView,
    q: &ArmJointsDeg,
    in_jaws_mm: [f64; 3],
    yaw_deg: f64,
    seen_px: [f64; 2],
) -> Option<[f64; 2]> {
    let centre = |s: [f64; 2]| prediction(view, q, in_jaws_mm, s, yaw_deg).map(|p| p.centre_px);
    let mut s = [0.0, 0.0];
    for _ in 0..SOLVE_ROUNDS {
        let c = centre(s)?;
        let cx = centre([s[0] + JACOBIAN_STEP_MM, s[1]])?;
        let cy = centre([s[0], s[1] + JACOBIAN_STEP_MM])?;
        let h = JACOBIAN_STEP_MM;
        // Columns: pixels per mm of robot x and of robot y.
        let j = nalgebra::Matrix2::new(
            (cx[0] - c[0]) / h,
            (cy[0] - c[0]) / h,
            (cx[1] - c[1]) / h,
            (cy[1] - c[1]) / h,
        );
        let step = j.try_inverse()? * nalgebra::Vector2::new(seen_px[0] - c[0], seen_px[1] - c[1]);
        s = [s[0] + step.x, s[1] + step.y];
        if step.norm() < 1e-6 {
            break;
        }
    }
    Some(s)
}

/// What one look at the approach point measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AlignReading {
    /// Where the cube appears when the jaws are exactly over it, px.
    pub expected_px: [f64; 2],
    /// The centroid of its colour blob, px, when one was found.
    pub seen_px: Option<[f64; 2]>,
    pub blob_px: f64,
    pub expected_area_px: f64,
    /// The cube's offset on the board from where the jaws are (robot x, y), mm: the target's
    /// correction.
    pub shift_mm: Option<[f64; 2]>,
    /// Why nothing was measured, when it was not.
    pub reason: Option<String>,
}

impl AlignReading {
    fn missed(expected: &Prediction, blob_px: f64, why: String) -> AlignReading {
        AlignReading {
            expected_px: expected.centre_px,
            seen_px: None,
            blob_px,
            expected_area_px: expected.area_px,
            shift_mm: None,
            reason: Some(why),
        }
    }
}

/// The measurement with its reusable parts.
pub struct Aligner {
    view: JawView,
    labeller: RegionLabeller,
    settings: VisualServo,
}

impl Aligner {
    pub fn new(config: &Config) -> Result<Aligner, VisionError> {
        Ok(Aligner {
            view: JawView::from_config(config),
            labeller: RegionLabeller::new(config)?,
            settings: config.sort.servo.clone(),
        })
    }

    /// Measures the `color` cube (its faces turned `yaw_deg`, its centre planned at
    /// `in_jaws_mm` in the jaw frame) below the jaws in a BGR frame taken at the approach
    /// point `q`.
    pub fn measure(
        &mut self,
        bgr: &Mat,
        q: &ArmJointsDeg,
        color: &str,
        yaw_deg: f64,
        in_jaws_mm: [f64; 3],
    ) -> Result<AlignReading, VisionError> {
        let Some(expected) = prediction(&self.view, q, in_jaws_mm, [0.0, 0.0], yaw_deg) else {
            let nowhere = Prediction {
                outline: Vec::new(),
                centre_px: [0.0, 0.0],
                area_px: 0.0,
            };
            return Ok(AlignReading::missed(
                &nowhere,
                0.0,
                "the cube below the jaws would be behind the camera".into(),
            ));
        };
        let Some(class) = self.labeller.colors.names.iter().position(|n| n == color) else {
            return Ok(AlignReading::missed(
                &expected,
                0.0,
                format!("no colour class {color}"),
            ));
        };
        let Some(region) = self.region(&expected, bgr.cols(), bgr.rows()) else {
            return Ok(AlignReading::missed(
                &expected,
                0.0,
                "the cube is expected out of the camera's view".into(),
            ));
        };
        let labels = self.labeller.labels(bgr, region)?;
        let label = u8::try_from(class + 1).unwrap_or(u8::MAX);
        let blob = nearest_blob(
            labels.data_bytes()?,
            region,
            label,
            [
                expected.centre_px[0] - f64::from(region.x),
                expected.centre_px[1] - f64::from(region.y),
            ],
        )?;
        let Some((area, local)) = blob else {
            return Ok(AlignReading::missed(
                &expected,
                0.0,
                format!("no {color} blob near where the cube is expected"),
            ));
        };
        let seen = [
            local[0] + f64::from(region.x),
            local[1] + f64::from(region.y),
        ];
        let off = (seen[0] - expected.centre_px[0]).hypot(seen[1] - expected.centre_px[1]);
        if area < self.settings.min_area_ratio * expected.area_px {
            return Ok(AlignReading::missed(
                &expected,
                area,
                format!(
                    "the {color} blob nearest the expected cube has {area:.0} px, at least {:.0} \
                     px needed",
                    self.settings.min_area_ratio * expected.area_px
                ),
            ));
        }
        if off > self.settings.search_radius_px {
            return Ok(AlignReading::missed(
                &expected,
                area,
                format!(
                    "the nearest {color} blob is {off:.0} px from the expected cube, more than \
                     {:.0} px",
                    self.settings.search_radius_px
                ),
            ));
        }
        let shift = shift_for(&self.view, q, in_jaws_mm, yaw_deg, seen);
        Ok(AlignReading {
            expected_px: expected.centre_px,
            seen_px: Some(seen),
            blob_px: area,
            expected_area_px: expected.area_px,
            shift_mm: shift,
            reason: shift
                .is_none()
                .then(|| "the view cannot turn the offset into mm".to_string()),
        })
    }

    /// The part of the frame within `search_radius_px` of the expected outline.
    fn region(&self, expected: &Prediction, width: i32, height: i32) -> Option<Rect> {
        padded_rect(
            bounds(&expected.outline),
            self.settings.search_radius_px,
            width,
            height,
        )
    }
}

/// The connected blob of `label` in a `region`-sized label image whose centroid is nearest
/// `near` (region pixels): its area and centroid.
fn nearest_blob(
    labels: &[u8],
    region: Rect,
    label: u8,
    near: [f64; 2],
) -> Result<Option<(f64, [f64; 2])>, VisionError> {
    let mask: Vec<u8> = labels
        .iter()
        .map(|&l| if l == label { 255 } else { 0 })
        .collect();
    let mask = Mat::new_rows_cols_with_data(region.height, region.width, &mask)?;
    let (mut out, mut stats, mut centroids) = (Mat::default(), Mat::default(), Mat::default());
    let n = opencv::imgproc::connected_components_with_stats(
        &mask,
        &mut out,
        &mut stats,
        &mut centroids,
        8,
        opencv::core::CV_32S,
    )?;
    let mut best: Option<(f64, f64, [f64; 2])> = None;
    for k in 1..n {
        let area = f64::from(*stats.at_2d::<i32>(k, opencv::imgproc::CC_STAT_AREA)?);
        let c = [
            *centroids.at_2d::<f64>(k, 0)?,
            *centroids.at_2d::<f64>(k, 1)?,
        ];
        let d = (c[0] - near[0]).hypot(c[1] - near[1]);
        // Specks of colour noise are no cube.
        if area < 20.0 {
            continue;
        }
        if best.is_none_or(|(bd, _, _)| d < bd) {
            best = Some((d, area, c));
        }
    }
    Ok(best.map(|(_, a, c)| (a, c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> (JawView, [f64; 3]) {
        let config = crate::config::shipped();
        (
            JawView::from_config(&config),
            [0.0, 0.0, config.pick.approach_mm],
        )
    }

    /// A tilted approach point of the shipped arm (above a cube near the board's centre).
    const ABOVE: ArmJointsDeg = [5.0, 30.0, 70.0, 60.0, 10.0];

    #[test]
    fn a_square_has_its_area_and_centre() {
        let (a, c) = area_centroid(&vec![[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]);
        assert!(
            (a - 8.0).abs() < 1e-12 && (c[0] - 2.0).abs() < 1e-12 && (c[1] - 1.0).abs() < 1e-12
        );
    }

    #[test]
    fn the_cube_where_the_jaws_are_needs_no_correction() {
        let (v, depth) = view();
        let p = prediction(&v, &ABOVE, depth, [0.0, 0.0], 0.0).unwrap();
        let s = shift_for(&v, &ABOVE, depth, 0.0, p.centre_px).unwrap();
        assert!(s[0].abs() < 1e-6 && s[1].abs() < 1e-6, "{s:?}");
    }

    #[test]
    fn a_known_image_offset_gives_the_known_correction() {
        let (v, depth) = view();
        for truth in [[4.0, -3.0], [-7.5, 2.0], [0.0, 10.0], [12.0, 12.0]] {
            let seen = prediction(&v, &ABOVE, depth, truth, 20.0)
                .unwrap()
                .centre_px;
            let s = shift_for(&v, &ABOVE, depth, 20.0, seen).unwrap();
            assert!(
                (s[0] - truth[0]).abs() < 1e-3 && (s[1] - truth[1]).abs() < 1e-3,
                "{s:?} vs {truth:?}"
            );
        }
    }

    #[test]
    fn the_correction_scales_with_the_depth() {
        // The same pixel offset is a larger shift when the cube is further from the camera.
        let (v, depth) = view();
        let p = prediction(&v, &ABOVE, depth, [0.0, 0.0], 0.0).unwrap();
        let seen = [p.centre_px[0] + 20.0, p.centre_px[1]];
        let near = shift_for(&v, &ABOVE, depth, 0.0, seen).unwrap();
        let p_far = prediction(
            &v,
            &ABOVE,
            [depth[0], depth[1], depth[2] + 40.0],
            [0.0, 0.0],
            0.0,
        )
        .unwrap();
        let seen_far = [p_far.centre_px[0] + 20.0, p_far.centre_px[1]];
        let far = shift_for(
            &v,
            &ABOVE,
            [depth[0], depth[1], depth[2] + 40.0],
            0.0,
            seen_far,
        )
        .unwrap();
        let (n, f) = (near[0].hypot(near[1]), far[0].hypot(far[1]));
        assert!(
            n > 0.5 && f > 1.1 * n,
            "{n} mm at {depth:?} mm vs {f} mm further"
        );
    }

    #[test]
    fn where_the_cube_is_expected_does_not_depend_on_the_arm_joints() {
        // Camera and jaws ride together: a base or shoulder error moves both alike.
        let (v, depth) = view();
        let a = prediction(&v, &ABOVE, depth, [0.0, 0.0], 0.0).unwrap();
        let moved = [
            ABOVE[0] + 6.0,
            ABOVE[1] - 4.0,
            ABOVE[2] + 3.0,
            ABOVE[3],
            ABOVE[4],
        ];
        let b = prediction(&v, &moved, depth, [0.0, 0.0], 6.0).unwrap();
        let d = (a.centre_px[0] - b.centre_px[0]).hypot(a.centre_px[1] - b.centre_px[1]);
        assert!(d < 3.0, "{d} px");
    }
}
