//! How much of a convex outline the camera sees: cut to the frame, less what convex occluders
//! in front of it (the open jaws' fingers) cover; its area and area centroid. The visual
//! servo's look compares a blob with this, so that a cube half behind a finger or the frame's
//! edge is not taken for a smaller (more distant) one. Pure polygon maths.

use super::jaw_view::Outline;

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

/// The part of `subject` inside the convex `clip` (Sutherland-Hodgman; either orientation).
pub fn clip(subject: &Outline, clip: &Outline) -> Outline {
    if clip.len() < 3 {
        return Vec::new();
    }
    let orientation = if signed_area(clip) < 0.0 { -1.0 } else { 1.0 };
    let mut out = subject.clone();
    for (a, b) in clip.iter().zip(clip.iter().cycle().skip(1)) {
        if out.is_empty() {
            break;
        }
        let side = |p: &[f64; 2]| {
            orientation * ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]))
        };
        let input = std::mem::take(&mut out);
        for (p, q) in input.iter().zip(input.iter().cycle().skip(1)) {
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                out.push(*p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
    }
    out
}

fn signed_area(outline: &Outline) -> f64 {
    outline
        .iter()
        .zip(outline.iter().cycle().skip(1))
        .map(|(p, q)| p[0] * q[1] - q[0] * p[1])
        .sum::<f64>()
        / 2.0
}

/// The area and centroid of `outline` inside a `width` x `height` frame less what the
/// `occluders` cover (taken not to overlap one another inside it).
pub fn visible(
    outline: &Outline,
    width: f64,
    height: f64,
    occluders: &[Outline],
) -> (f64, [f64; 2]) {
    let frame = vec![[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]];
    let inside = clip(outline, &frame);
    let (mut area, c) = area_centroid(&inside);
    let (mut mx, mut my) = (area * c[0], area * c[1]);
    for o in occluders {
        let (a, oc) = area_centroid(&clip(&inside, o));
        area -= a;
        mx -= a * oc[0];
        my -= a * oc[1];
    }
    if area < 1e-9 {
        return (0.0, c);
    }
    (area, [mx / area, my / area])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, side: f64) -> Outline {
        vec![
            [x0, y0],
            [x0 + side, y0],
            [x0 + side, y0 + side],
            [x0, y0 + side],
        ]
    }

    #[test]
    fn a_square_has_its_area_and_centre() {
        let (a, c) = area_centroid(&vec![[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]);
        assert!(
            (a - 8.0).abs() < 1e-12 && (c[0] - 2.0).abs() < 1e-12 && (c[1] - 1.0).abs() < 1e-12
        );
    }

    #[test]
    fn the_frame_edge_and_an_occluder_cut_the_visible_part() {
        // A 10 x 10 square half out of the frame's right edge, its lower left quarter behind
        // an occluder given clockwise.
        let s = square(95.0, 0.0, 10.0);
        let (a, c) = visible(&s, 100.0, 50.0, &[]);
        assert!((a - 50.0).abs() < 1e-9, "{a}");
        assert!(
            (c[0] - 97.5).abs() < 1e-9 && (c[1] - 5.0).abs() < 1e-9,
            "{c:?}"
        );
        let mut occluder = square(90.0, 5.0, 7.5);
        occluder.reverse();
        let (a, c) = visible(&s, 100.0, 50.0, &[occluder]);
        // The half left is 5 x 10; the occluder covers its 2.5 x 5 lower-left part.
        assert!((a - 37.5).abs() < 1e-9, "{a}");
        let want_x = (50.0 * 97.5 - 12.5 * 96.25) / 37.5;
        let want_y = (50.0 * 5.0 - 12.5 * 7.5) / 37.5;
        assert!(
            (c[0] - want_x).abs() < 1e-9 && (c[1] - want_y).abs() < 1e-9,
            "{c:?}"
        );
    }

    #[test]
    fn an_outline_out_of_the_frame_has_nothing_visible() {
        let (a, _) = visible(&square(200.0, 0.0, 10.0), 100.0, 50.0, &[]);
        assert_eq!(a, 0.0);
    }
}
