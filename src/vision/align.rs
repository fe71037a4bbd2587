//! The visual servo's eyes at the approach point: where the target cube appears when the open
//! jaws are exactly over it ([`JawView::cube_ahead`]: the camera mount, the wrist roll and the
//! jaws, not FK, which is what is wrong), where its colour blob is in the frame and how large,
//! and the offset of the cube (robot x, y, z, mm) that explains both: the blob's centre gives
//! the offset across the view, its size against the cube's known edge its depth (how far off
//! the jaws stand along the approach).
//!
//! The open jaws' fingers are in view below the cube: where they truly appear
//! ([`super::jaw_tips`]) turns the camera's expected view onto them first, so the offset is
//! measured from the jaws the camera sees (a bent bracket cancels) rather than from the mount.
//!
//! The maths ([`prediction`], [`shift_for`], [`turn_for`]) is pure; [`Aligner::measure`] adds
//! the image.

use super::VisionError;
use super::jaw_tips::TipShift;
use super::jaw_view::{JawView, Outline, bounds};
use super::region_labels::{RegionLabeller, padded_rect};
pub use super::visible_area::area_centroid;
use super::visible_area::visible;
use crate::config::{Config, VisualServo};
use crate::joint::ArmJointsDeg;
use nalgebra::{UnitQuaternion, Vector3};
use opencv::core::{Mat, Rect};
use opencv::prelude::*;

/// Gauss-Newton rounds of [`shift_for`] and [`turn_for`]; the projection is nearly linear over
/// a few cm, so a few settle it to far under a micrometre.
const SOLVE_ROUNDS: usize = 8;
/// Step of the numeric Jacobian, mm (and mrad for the camera's turn).
const JACOBIAN_STEP_MM: f64 = 0.5;
/// Specks of colour noise smaller than this are no cube, px.
const SPECK_PX: f64 = 20.0;

/// Where the cube is expected in the image.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub outline: Outline,
    /// The centroid of its visible part (in the frame, not behind a finger), px.
    pub centre_px: [f64; 2],
    /// The area of its visible part, px.
    pub area_px: f64,
}

/// What the camera at `q` is taken to see: the view (turned onto the jaw tips, when they were
/// found), the frame's size and the open fingers in front of the cube.
#[derive(Debug, Clone)]
pub struct Sight<'a> {
    pub view: &'a JawView,
    pub q: &'a ArmJointsDeg,
    /// Where the plan puts the cube's centre in the jaw frame, mm.
    pub in_jaws_mm: [f64; 3],
    pub yaw_deg: f64,
    pub frame_px: [f64; 2],
    pub fingers: Vec<Outline>,
}

/// The cube at `in_jaws_mm` in the jaw frame, moved `shift_mm` (robot x, y, z), as the camera
/// sees it; `None` when it is behind the camera.
pub fn prediction(sight: &Sight, shift_mm: [f64; 3]) -> Option<Prediction> {
    let outline = sight
        .view
        .cube_ahead(sight.q, sight.in_jaws_mm, shift_mm, sight.yaw_deg)?;
    let [w, h] = sight.frame_px;
    let (area_px, centre_px) = visible(&outline, w, h, &sight.fingers);
    Some(Prediction {
        outline,
        centre_px,
        area_px,
    })
}

/// The blob a look found: its centroid and area, px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    pub centre_px: [f64; 2],
    pub area_px: f64,
}

/// The cube's offset (robot x, y, z, mm) that puts its expected centre on the seen one and,
/// `with_depth`, its visible area on the seen area (the square roots, so that both residuals
/// are pixels): Gauss-Newton on the projection. Without depth the offset is across the view
/// only (z = 0). `None` when the view cannot tell (behind the camera, a singular Jacobian).
pub fn shift_for(sight: &Sight, seen: &Seen, with_depth: bool) -> Option<[f64; 3]> {
    let residual = |s: [f64; 3]| -> Option<Vec<f64>> {
        let p = prediction(sight, s)?;
        let mut r = vec![
            p.centre_px[0] - seen.centre_px[0],
            p.centre_px[1] - seen.centre_px[1],
        ];
        if with_depth {
            r.push(p.area_px.max(0.0).sqrt() - seen.area_px.max(0.0).sqrt());
        }
        Some(r)
    };
    let n = if with_depth { 3 } else { 2 };
    let mut s = [0.0; 3];
    for _ in 0..SOLVE_ROUNDS {
        let r0 = residual(s)?;
        let mut j = nalgebra::DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            let mut t = s;
            if let Some(v) = t.get_mut(k) {
                *v += JACOBIAN_STEP_MM;
            }
            let rk = residual(t)?;
            for (row, (a, b)) in rk.iter().zip(&r0).enumerate() {
                if let Some(v) = j.get_mut((row, k)) {
                    *v = (a - b) / JACOBIAN_STEP_MM;
                }
            }
        }
        let step = j.try_inverse()? * -nalgebra::DVector::from_vec(r0);
        for (v, d) in s.iter_mut().zip(step.iter()) {
            *v += d;
        }
        if step.norm() < 1e-6 {
            break;
        }
    }
    s.iter().all(|v| v.is_finite()).then_some(s)
}

/// The turn of the camera about its own x and y axes (beyond the mount) that moves the
/// expected finger tips of `view` at `q` by `shift_px` on average: where the jaws are seen,
/// the camera truly points. `None` when no tip is in front of the camera.
pub fn turn_for(
    view: &JawView,
    q: &ArmJointsDeg,
    gap_mm: f64,
    shift_px: [f64; 2],
) -> Option<UnitQuaternion<f64>> {
    let turn = |r: [f64; 2]| UnitQuaternion::from_scaled_axis(Vector3::new(r[0], r[1], 0.0));
    let mean_tip = |r: [f64; 2]| -> Option<[f64; 2]> {
        let tips: Vec<[f64; 2]> = view
            .with_camera_turn(turn(r))
            .open_fingers(q, gap_mm)
            .into_iter()
            .filter_map(|(tip, _)| tip)
            .collect();
        let n = tips.len();
        (n > 0).then(|| {
            let (x, y) = tips
                .iter()
                .fold((0.0, 0.0), |(x, y), t| (x + t[0], y + t[1]));
            [x / n as f64, y / n as f64]
        })
    };
    let start = mean_tip([0.0, 0.0])?;
    let goal = [start[0] + shift_px[0], start[1] + shift_px[1]];
    let h = JACOBIAN_STEP_MM * 1e-3;
    let mut r = [0.0, 0.0];
    for _ in 0..SOLVE_ROUNDS {
        let c = mean_tip(r)?;
        let cx = mean_tip([r[0] + h, r[1]])?;
        let cy = mean_tip([r[0], r[1] + h])?;
        let j = nalgebra::Matrix2::new(
            (cx[0] - c[0]) / h,
            (cy[0] - c[0]) / h,
            (cx[1] - c[1]) / h,
            (cy[1] - c[1]) / h,
        );
        let step = j.try_inverse()? * nalgebra::Vector2::new(goal[0] - c[0], goal[1] - c[1]);
        r = [r[0] + step.x, r[1] + step.y];
        if step.norm() < 1e-9 {
            break;
        }
    }
    Some(turn(r))
}

/// What one look at the approach point measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AlignReading {
    /// Where the cube appears when the jaws are exactly over it, px (the view turned onto the
    /// fingers when they were found).
    pub expected_px: [f64; 2],
    /// The centroid of its colour blob, px, when one was found.
    pub seen_px: Option<[f64; 2]>,
    pub blob_px: f64,
    pub expected_area_px: f64,
    /// The cube's offset from where the jaws are (robot x, y, z), mm: the target's
    /// correction.
    pub shift_mm: Option<[f64; 3]>,
    /// Where the open fingers were found against the mount's prediction.
    pub jaws: Option<TipShift>,
    /// Why they were not, when they were not.
    pub jaws_missed: Option<String>,
    /// The camera's turn beyond the mount the look used (about its x and y axes, deg): the
    /// median of the looks so far that found the fingers (none: the mount as it is) ...
    pub turn_deg: Option<[f64; 2]>,
    /// ... and how many looks that is.
    pub turns_used: usize,
    /// Why nothing was measured, when it was not.
    pub reason: Option<String>,
}

/// The cube the look is for: its colour, yaw and planned place in the jaws, and where the
/// other cubes of its colour lie from it on the board (robot x, y, z, mm): a blob nearer
/// where one of them is expected is that cube, not the target.
#[derive(Debug, Clone, PartialEq)]
pub struct Target<'a> {
    pub color: &'a str,
    pub yaw_deg: f64,
    pub in_jaws_mm: [f64; 3],
    pub others_mm: &'a [[f64; 3]],
}

/// The measurement with its reusable parts.
pub struct Aligner {
    view: JawView,
    labeller: RegionLabeller,
    settings: VisualServo,
    /// The camera's turn (about its x and y axes, rad) each look that found the fingers
    /// measured: the bracket is one piece of metal, so the look uses their median (one
    /// look misled by the board's dark squares is outvoted), also when it found none itself.
    turns: Vec<[f64; 2]>,
}

/// The component-wise median of `turns` (none when empty).
fn median_turn(turns: &[[f64; 2]]) -> Option<[f64; 2]> {
    let median = |k: usize| {
        let mut v: Vec<f64> = turns.iter().filter_map(|t| t.get(k).copied()).collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        match n {
            0 => None,
            _ if n % 2 == 1 => v.get(n / 2).copied(),
            _ => Some((v.get(n / 2 - 1)? + v.get(n / 2)?) / 2.0),
        }
    };
    Some([median(0)?, median(1)?])
}

impl Aligner {
    pub fn new(config: &Config) -> Result<Aligner, VisionError> {
        Ok(Aligner {
            view: JawView::from_config(config),
            labeller: RegionLabeller::new(config)?,
            settings: config.sort.servo.clone(),
            turns: Vec::new(),
        })
    }

    /// The camera's turn beyond the mount the looks so far found from the jaw fingers (their
    /// median), if any did.
    pub fn camera_turn(&self) -> Option<UnitQuaternion<f64>> {
        median_turn(&self.turns)
            .map(|[x, y]| UnitQuaternion::from_scaled_axis(Vector3::new(x, y, 0.0)))
    }

    /// Measures the `target` cube below the jaws in a BGR frame taken at the approach point
    /// `q`.
    pub fn measure(
        &mut self,
        bgr: &Mat,
        q: &ArmJointsDeg,
        target: &Target,
    ) -> Result<AlignReading, VisionError> {
        let gap = self.settings.jaw_gap_mm;
        let outlines = |v: &JawView| -> Vec<Outline> {
            v.open_fingers(q, gap)
                .into_iter()
                .filter_map(|(_, o)| o)
                .collect()
        };
        let (jaws, jaws_missed) = if self.settings.jaw_search_px > 0.0 {
            match super::jaw_tips::find(
                bgr,
                &self.view.open_fingers(q, gap),
                self.settings.jaw_search_px,
                self.settings.jaw_max_value,
            )? {
                Ok(t) => (Some(t), None),
                Err(why) => (None, Some(why)),
            }
        } else {
            (None, None)
        };
        if let Some(turn) = jaws
            .as_ref()
            .and_then(|t| turn_for(&self.view, q, gap, t.shift_px))
        {
            let v = turn.scaled_axis();
            self.turns.push([v.x, v.y]);
        }
        let turns_used = self.turns.len();
        let turned = self.camera_turn().map(|t| self.view.with_camera_turn(t));
        let view = turned.as_ref().unwrap_or(&self.view);
        let sight = Sight {
            view,
            q,
            in_jaws_mm: target.in_jaws_mm,
            yaw_deg: target.yaw_deg,
            frame_px: [f64::from(bgr.cols()), f64::from(bgr.rows())],
            fingers: outlines(view),
        };
        let mut reading = AlignReading {
            expected_px: [0.0, 0.0],
            seen_px: None,
            blob_px: 0.0,
            expected_area_px: 0.0,
            shift_mm: None,
            jaws,
            jaws_missed,
            turn_deg: median_turn(&self.turns).map(|t| t.map(f64::to_degrees)),
            turns_used,
            reason: None,
        };
        let missed = |mut r: AlignReading, why: String| {
            r.reason = Some(why);
            Ok(r)
        };
        let Some(expected) = prediction(&sight, [0.0; 3]) else {
            return missed(
                reading,
                "the cube below the jaws would be behind the camera".into(),
            );
        };
        reading.expected_px = expected.centre_px;
        reading.expected_area_px = expected.area_px;
        let color = target.color;
        let Some(class) = self.labeller.colors.names.iter().position(|n| n == color) else {
            return missed(reading, format!("no colour class {color}"));
        };
        let Some(region) = self.region(&expected, bgr.cols(), bgr.rows()) else {
            return missed(
                reading,
                "the cube is expected out of the camera's view".into(),
            );
        };
        let labels = self.labeller.labels(bgr, region)?;
        let label = u8::try_from(class + 1).unwrap_or(u8::MAX);
        let origin = [f64::from(region.x), f64::from(region.y)];
        let blobs = blobs(labels.data_bytes()?, region, label, origin)?;
        let others: Vec<[f64; 2]> = target
            .others_mm
            .iter()
            .filter_map(|d| prediction(&sight, *d).map(|p| p.centre_px))
            .collect();
        let min_area = self.settings.min_area_ratio * expected.area_px;
        let big: Vec<Seen> = blobs
            .iter()
            .filter(|b| b.area_px >= min_area)
            .copied()
            .collect();
        let Some(blob) = pick_target(&big, expected.centre_px, &others, expected.area_px.sqrt())
        else {
            let why = match blobs.iter().map(|b| b.area_px).reduce(f64::max) {
                None => format!("no {color} blob near where the cube is expected"),
                Some(a) => format!(
                    "the largest {color} blob near the expected cube has {a:.0} px, at least \
                     {min_area:.0} px needed"
                ),
            };
            return missed(reading, why);
        };
        let blob = &blob;
        reading.seen_px = Some(blob.centre_px);
        reading.blob_px = blob.area_px;
        let off = (blob.centre_px[0] - expected.centre_px[0])
            .hypot(blob.centre_px[1] - expected.centre_px[1]);
        if off > self.settings.search_radius_px {
            return missed(
                reading,
                format!(
                    "the nearest {color} blob is {off:.0} px from the expected cube, more than \
                     {:.0} px",
                    self.settings.search_radius_px
                ),
            );
        }
        reading.shift_mm = shift_for(&sight, blob, true).or_else(|| shift_for(&sight, blob, false));
        if reading.shift_mm.is_none() {
            reading.reason = Some("the view cannot turn the offset into mm".to_string());
        }
        Ok(reading)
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

/// The blob that is the target among `blobs` of its colour: each, taken for the target,
/// implies an image shift of the expected cubes of that colour (the target at `expected_px`,
/// the others at `others_px`); the one whose shift puts the most other cubes on a blob (within
/// `near_px`) and the fewest on none wins, the nearest to `expected_px` among equals. Another
/// cube's blob is then not taken for the target when the jaws miss by more than half the
/// cubes' spacing.
pub fn pick_target(
    blobs: &[Seen],
    expected_px: [f64; 2],
    others_px: &[[f64; 2]],
    near_px: f64,
) -> Option<Seen> {
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let score = |b: &Seen| -> i64 {
        let t = [
            b.centre_px[0] - expected_px[0],
            b.centre_px[1] - expected_px[1],
        ];
        others_px
            .iter()
            .map(|o| {
                let at = [o[0] + t[0], o[1] + t[1]];
                if blobs.iter().any(|c| dist(c.centre_px, at) < near_px) {
                    1
                } else {
                    -1
                }
            })
            .sum()
    };
    blobs
        .iter()
        .map(|b| (score(b), dist(b.centre_px, expected_px), *b))
        .max_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)))
        .map(|(_, _, b)| b)
}

/// The connected blobs of `label` in a `region`-sized label image (its corner at `origin` in
/// the frame), specks left out: their frame centroids and areas.
fn blobs(
    labels: &[u8],
    region: Rect,
    label: u8,
    origin: [f64; 2],
) -> Result<Vec<Seen>, VisionError> {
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
    let mut found = Vec::new();
    for k in 1..n {
        let area = f64::from(*stats.at_2d::<i32>(k, opencv::imgproc::CC_STAT_AREA)?);
        if area < SPECK_PX {
            continue;
        }
        found.push(Seen {
            centre_px: [
                *centroids.at_2d::<f64>(k, 0)? + origin[0],
                *centroids.at_2d::<f64>(k, 1)? + origin[1],
            ],
            area_px: area,
        });
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tilted approach point of the shipped arm (above a cube near the board's centre).
    const ABOVE: ArmJointsDeg = [5.0, 30.0, 70.0, 60.0, 10.0];

    fn view() -> (JawView, [f64; 3]) {
        let config = crate::config::shipped();
        (
            JawView::from_config(&config),
            [0.0, 0.0, config.pick.approach_mm],
        )
    }

    fn sight<'a>(v: &'a JawView, q: &'a ArmJointsDeg, depth: [f64; 3], yaw: f64) -> Sight<'a> {
        Sight {
            view: v,
            q,
            in_jaws_mm: depth,
            yaw_deg: yaw,
            frame_px: [1280.0, 720.0],
            fingers: Vec::new(),
        }
    }

    fn seen_at(s: &Sight, truth: [f64; 3]) -> Seen {
        let p = prediction(s, truth).unwrap();
        Seen {
            centre_px: p.centre_px,
            area_px: p.area_px,
        }
    }

    #[test]
    fn the_cube_where_the_jaws_are_needs_no_correction() {
        let (v, depth) = view();
        let s = sight(&v, &ABOVE, depth, 0.0);
        let got = shift_for(&s, &seen_at(&s, [0.0; 3]), true).unwrap();
        assert!(got.iter().all(|g| g.abs() < 1e-6), "{got:?}");
    }

    #[test]
    fn a_known_offset_in_three_dimensions_is_recovered_from_centre_and_size() {
        let (v, depth) = view();
        let s = sight(&v, &ABOVE, depth, 20.0);
        for truth in [
            [4.0, -3.0, 0.0],
            [-7.5, 2.0, -15.0],
            [0.0, 10.0, 12.0],
            [12.0, 12.0, -25.0],
        ] {
            let got = shift_for(&s, &seen_at(&s, truth), true).unwrap();
            assert!(
                got.iter().zip(&truth).all(|(g, t)| (g - t).abs() < 1e-3),
                "{got:?} vs {truth:?}"
            );
        }
    }

    #[test]
    fn without_depth_the_offset_lies_across_the_view() {
        let (v, depth) = view();
        let s = sight(&v, &ABOVE, depth, 20.0);
        let got = shift_for(&s, &seen_at(&s, [4.0, -3.0, 0.0]), false).unwrap();
        assert!(
            (got[0] - 4.0).abs() < 1e-3 && (got[1] + 3.0).abs() < 1e-3 && got[2] == 0.0,
            "{got:?}"
        );
    }

    #[test]
    fn a_lower_cube_looks_smaller() {
        let (v, depth) = view();
        let s = sight(&v, &ABOVE, depth, 0.0);
        let (at, low) = (
            prediction(&s, [0.0; 3]).unwrap(),
            prediction(&s, [0.0, 0.0, -20.0]).unwrap(),
        );
        assert!(
            low.area_px < 0.95 * at.area_px,
            "{} vs {}",
            low.area_px,
            at.area_px
        );
    }

    #[test]
    fn a_finger_in_front_of_the_cube_hides_part_of_it() {
        let (v, depth) = view();
        let mut s = sight(&v, &ABOVE, depth, 0.0);
        let whole = prediction(&s, [0.0; 3]).unwrap();
        let (x0, y0, x1, y1) = bounds(&whole.outline);
        let xm = (x0 + x1) / 2.0;
        s.fingers = vec![vec![
            [x0 - 5.0, y0 - 5.0],
            [xm, y0 - 5.0],
            [xm, y1 + 5.0],
            [x0 - 5.0, y1 + 5.0],
        ]];
        let half = prediction(&s, [0.0; 3]).unwrap();
        assert!(half.area_px < 0.7 * whole.area_px && half.centre_px[0] > whole.centre_px[0]);
    }

    #[test]
    fn the_camera_turn_moves_the_tips_by_the_shift() {
        let (v, _) = view();
        let shift = [30.0, -45.0];
        let turn = turn_for(&v, &ABOVE, 50.0, shift).unwrap();
        let mean = |w: &JawView| {
            let t: Vec<[f64; 2]> = w
                .open_fingers(&ABOVE, 50.0)
                .into_iter()
                .filter_map(|(t, _)| t)
                .collect();
            [
                t.iter().map(|p| p[0]).sum::<f64>() / t.len() as f64,
                t.iter().map(|p| p[1]).sum::<f64>() / t.len() as f64,
            ]
        };
        let (a, b) = (mean(&v), mean(&v.with_camera_turn(turn)));
        assert!(
            (b[0] - a[0] - shift[0]).abs() < 0.01 && (b[1] - a[1] - shift[1]).abs() < 0.01,
            "{a:?} -> {b:?}"
        );
    }

    #[test]
    fn where_the_cube_is_expected_does_not_depend_on_the_arm_joints() {
        // Camera and jaws ride together: a base or shoulder error moves both alike.
        let (v, depth) = view();
        let a = prediction(&sight(&v, &ABOVE, depth, 0.0), [0.0; 3]).unwrap();
        let moved = [
            ABOVE[0] + 6.0,
            ABOVE[1] - 4.0,
            ABOVE[2] + 3.0,
            ABOVE[3],
            ABOVE[4],
        ];
        let b = prediction(&sight(&v, &moved, depth, 6.0), [0.0; 3]).unwrap();
        let d = (a.centre_px[0] - b.centre_px[0]).hypot(a.centre_px[1] - b.centre_px[1]);
        assert!(d < 3.0, "{d} px");
    }

    #[test]
    fn another_cube_of_the_colour_nearer_the_prediction_is_not_the_target() {
        // The jaws miss by 60 px to the right; another cube of the colour lies 100 px right of
        // the target: its blob is nearer the prediction, but only the target's blob puts the
        // other cube on a blob.
        let blob = |x: f64| Seen {
            centre_px: [x, 300.0],
            area_px: 1000.0,
        };
        let (target, other) = (blob(440.0), blob(540.0));
        let got = pick_target(&[other, target], [500.0, 300.0], &[[600.0, 300.0]], 40.0);
        assert_eq!(got, Some(target));
        // Alone, the nearest blob is the target.
        let got = pick_target(&[blob(560.0), blob(470.0)], [500.0, 300.0], &[], 40.0);
        assert_eq!(got, Some(blob(470.0)));
    }

    #[test]
    fn the_fingers_are_found_where_they_were_drawn() {
        // A grey frame with board-like dark squares; the open fingers drawn dark 23 px right
        // and 17 px up of where the mount puts them.
        let v = view().0;
        let fingers = v.open_fingers(&ABOVE, 50.0);
        let (w, h) = (1280, 720);
        let mut frame = Mat::new_rows_cols_with_default(
            h,
            w,
            opencv::core::CV_8UC3,
            opencv::core::Scalar::all(150.0),
        )
        .unwrap();
        for k in 0..12 {
            let r = Rect::new(60 + 100 * k, 420 + 40 * (k % 3), 46, 46);
            opencv::imgproc::rectangle(
                &mut frame,
                r,
                opencv::core::Scalar::all(35.0),
                -1,
                opencv::imgproc::LINE_8,
                0,
            )
            .unwrap();
        }
        for (_, o) in &fingers {
            let pts: opencv::core::Vector<opencv::core::Point> = o
                .as_ref()
                .unwrap()
                .iter()
                .map(|p| opencv::core::Point::new((p[0] + 23.0) as i32, (p[1] - 17.0) as i32))
                .collect();
            opencv::imgproc::fill_convex_poly_def(
                &mut frame,
                &pts,
                opencv::core::Scalar::all(30.0),
            )
            .unwrap();
        }
        let found = super::super::jaw_tips::find(&frame, &fingers, 60.0, 90.0)
            .unwrap()
            .unwrap();
        assert!(
            (found.shift_px[0] - 23.0).abs() <= 1.0 && (found.shift_px[1] + 17.0).abs() <= 1.0,
            "{found:?}"
        );
        // Without the fingers drawn nothing stands out.
        let empty = Mat::new_rows_cols_with_default(
            h,
            w,
            opencv::core::CV_8UC3,
            opencv::core::Scalar::all(150.0),
        )
        .unwrap();
        assert!(
            super::super::jaw_tips::find(&empty, &fingers, 60.0, 90.0)
                .unwrap()
                .is_err()
        );
    }

    #[test]
    fn one_misled_look_is_outvoted_by_the_median() {
        let turns = [
            [0.02, -0.01],
            [0.021, -0.011],
            [-0.05, 0.04],
            [0.019, -0.009],
        ];
        let m = median_turn(&turns).unwrap();
        assert!(
            (m[0] - 0.0195).abs() < 1e-9 && (m[1] + 0.0095).abs() < 1e-9,
            "{m:?}"
        );
        assert_eq!(median_turn(&[]), None);
    }
}
