//! The jaw fingers' outlines in a grey frame: the dark blob of each finger near where the
//! model puts it, and points on its edge, each at the sub-pixel crossing of the grey level
//! halfway between the finger and what lies beyond it. Pure: bytes in, points out (the
//! calibration's look converts and undistorts them; the fit compares them with the predicted
//! fingers). The board's squares are as dark as the fingers: their region is left out, and
//! so is every edge point next to it.

use super::jaw_view::signed_distance;

/// A grey image, row-major, one byte a pixel.
pub struct Grey<'a> {
    pub width: usize,
    pub height: usize,
    pub bytes: &'a [u8],
}

impl Grey<'_> {
    fn at(&self, x: i64, y: i64) -> Option<u8> {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return None;
        }
        self.bytes
            .get(y as usize * self.width + x as usize)
            .copied()
    }
}

/// How the fingers are sought (`[calibration.jaws]`).
#[derive(Debug, Clone, PartialEq)]
pub struct JawSearch {
    /// A pixel darker than this is finger, grey level.
    pub max_grey: u8,
    /// The fingers are sought this far around their predicted outlines, px.
    pub search_px: f64,
    /// Edge points this close to the image's edge are dropped, px.
    pub border_px: f64,
    /// One edge point in this many is kept.
    pub point_step: usize,
    /// A dark blob smaller than this is not a finger, px.
    pub min_area_px: usize,
}

/// Pixels this close to the board's squares' outline count as the squares, px.
const SQUARES_MARGIN_PX: f64 = 3.0;

/// The points on the two fingers' edges (finger index, pixel), or `None` when they are not
/// found cleanly: fewer than two dark blobs of at least `min_area_px` within `search_px` of
/// the predicted outlines that stay clear of the search window's edge (a blob that runs into
/// it is joined to something dark). The two largest are the fingers, left to right as
/// predicted. Pixels in or next to the convex `squares` outline (the board's squares, as
/// dark as the fingers) are neither finger nor background.
pub fn finger_edges(
    grey: &Grey,
    predicted: &[Vec<[f64; 2]>; 2],
    squares: &[[f64; 2]],
    s: &JawSearch,
) -> Option<Vec<(usize, [f64; 2])>> {
    let masked = Masked {
        grey,
        squares: (squares.len() >= 3).then_some(squares),
    };
    let both: Vec<[f64; 2]> = predicted.iter().flatten().copied().collect();
    let window = Window::around(&both, s.search_px, grey)?;
    let mut blobs = blobs(&masked, &window, s.max_grey, s.min_area_px);
    blobs.sort_by_key(|b| std::cmp::Reverse(b.len()));
    blobs.truncate(2);
    if blobs.len() < 2 {
        return None;
    }
    let centre_x = |pts: &mut dyn Iterator<Item = f64>| {
        let (sum, n) = pts.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
        sum / n.max(1) as f64
    };
    blobs.sort_by(|a, b| {
        centre_x(&mut a.iter().map(|p| p.0 as f64))
            .total_cmp(&centre_x(&mut b.iter().map(|p| p.0 as f64)))
    });
    let [a, b] = predicted;
    let left_first = centre_x(&mut a.iter().map(|p| p[0])) <= centre_x(&mut b.iter().map(|p| p[0]));
    let mut out = Vec::new();
    for (k, blob) in blobs.iter().enumerate() {
        let finger = if left_first { k } else { 1 - k };
        for (n, p) in edge_points(&masked, blob, &window, s)
            .into_iter()
            .enumerate()
        {
            if n.is_multiple_of(s.point_step.max(1)) {
                out.push((finger, p));
            }
        }
    }
    Some(out)
}

/// The image with the board's squares left out: a pixel there has no grey level.
struct Masked<'a> {
    grey: &'a Grey<'a>,
    squares: Option<&'a [[f64; 2]]>,
}

impl Masked<'_> {
    fn at(&self, x: i64, y: i64) -> Option<u8> {
        let hidden = self
            .squares
            .is_some_and(|sq| signed_distance(sq, [x as f64, y as f64]) < SQUARES_MARGIN_PX);
        if hidden { None } else { self.grey.at(x, y) }
    }
}

/// A pixel rectangle of the image, inclusive.
struct Window {
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
    width: usize,
    height: usize,
}

impl Window {
    fn around(outline: &[[f64; 2]], margin: f64, grey: &Grey) -> Option<Window> {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in outline {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        let w = grey.width as i64 - 1;
        let h = grey.height as i64 - 1;
        let clip = |v: f64, hi: i64| (v.round() as i64).clamp(0, hi);
        let win = Window {
            x0: clip(x0 - margin, w),
            y0: clip(y0 - margin, h),
            x1: clip(x1 + margin, w),
            y1: clip(y1 + margin, h),
            width: grey.width,
            height: grey.height,
        };
        (win.x1 > win.x0 && win.y1 > win.y0).then_some(win)
    }

    fn inside(&self, x: i64, y: i64) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }

    /// Whether the window's edge is the image's there (a blob may run into it).
    fn at_image_edge(&self, x: i64, y: i64) -> bool {
        (x == 0 && self.x0 == 0)
            || (y == 0 && self.y0 == 0)
            || (x == self.width as i64 - 1 && self.x1 == x)
            || (y == self.height as i64 - 1 && self.y1 == y)
    }
}

/// The dark 4-connected blobs of the window of at least `min_area` pixels that stay clear
/// of the window's edge (away from the image's edge).
fn blobs(grey: &Masked, w: &Window, max_grey: u8, min_area: usize) -> Vec<Vec<(i64, i64)>> {
    let cols = (w.x1 - w.x0 + 1) as usize;
    let rows = (w.y1 - w.y0 + 1) as usize;
    let mut seen = vec![false; cols * rows];
    let idx = |x: i64, y: i64| (y - w.y0) as usize * cols + (x - w.x0) as usize;
    let dark = |x: i64, y: i64| grey.at(x, y).is_some_and(|g| g < max_grey);
    let mut out = Vec::new();
    for y in w.y0..=w.y1 {
        for x in w.x0..=w.x1 {
            if !dark(x, y) || seen.get(idx(x, y)).is_none_or(|v| *v) {
                continue;
            }
            let mut stack = vec![(x, y)];
            let mut pixels = Vec::new();
            let mut escapes = false;
            if let Some(v) = seen.get_mut(idx(x, y)) {
                *v = true;
            }
            while let Some((px, py)) = stack.pop() {
                pixels.push((px, py));
                let on_window_edge = px == w.x0 || px == w.x1 || py == w.y0 || py == w.y1;
                if on_window_edge && !w.at_image_edge(px, py) {
                    escapes = true;
                }
                for (nx, ny) in [(px + 1, py), (px - 1, py), (px, py + 1), (px, py - 1)] {
                    if w.inside(nx, ny)
                        && dark(nx, ny)
                        && seen.get(idx(nx, ny)).is_some_and(|v| !*v)
                    {
                        if let Some(v) = seen.get_mut(idx(nx, ny)) {
                            *v = true;
                        }
                        stack.push((nx, ny));
                    }
                }
            }
            if !escapes && pixels.len() >= min_area {
                out.push(pixels);
            }
        }
    }
    out
}

/// Sub-pixel points on the blob's edge: for each blob pixel and each 4-neighbour outside
/// the blob, the point between them where the grey level crosses halfway from the pixel's
/// to the background's two pixels out; none near the image's edge.
fn edge_points(grey: &Masked, blob: &[(i64, i64)], w: &Window, s: &JawSearch) -> Vec<[f64; 2]> {
    let cols = (w.x1 - w.x0 + 1) as usize;
    let mut member = vec![false; cols * (w.y1 - w.y0 + 1) as usize];
    let idx = |x: i64, y: i64| (y - w.y0) as usize * cols + (x - w.x0) as usize;
    for &(x, y) in blob {
        if let Some(m) = member.get_mut(idx(x, y)) {
            *m = true;
        }
    }
    let is_member = |x: i64, y: i64| w.inside(x, y) && member.get(idx(x, y)).copied() == Some(true);
    let (wf, hf) = (grey.grey.width as f64, grey.grey.height as f64);
    let mut out = Vec::new();
    let mut sorted = blob.to_vec();
    sorted.sort_unstable_by_key(|&(x, y)| (y, x));
    for (x, y) in sorted {
        for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
            if is_member(x + dx, y + dy) {
                continue;
            }
            let (Some(g_in), Some(g_out), Some(g_far)) = (
                grey.at(x, y),
                grey.at(x + dx, y + dy),
                grey.at(x + 2 * dx, y + 2 * dy),
            ) else {
                continue;
            };
            let (g_in, g_out, g_far) = (f64::from(g_in), f64::from(g_out), f64::from(g_far));
            let level = (g_in + g_far.max(g_out)) / 2.0;
            let t = if g_out > g_in {
                ((level - g_in) / (g_out - g_in)).clamp(0.0, 1.0)
            } else {
                0.5
            };
            let p = [x as f64 + t * dx as f64, y as f64 + t * dy as f64];
            let b = s.border_px;
            if p[0] < b || p[1] < b || p[0] > wf - 1.0 - b || p[1] > hf - 1.0 - b {
                continue;
            }
            out.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 200;
    const H: usize = 150;

    /// A 200 x 150 image of grey 130 with two dark (50) fingers, x 40..=59 and 120..=139,
    /// from y 40 into the bottom edge.
    fn image() -> Vec<u8> {
        let mut b = vec![130u8; W * H];
        for y in 40..H {
            for x in (40..60).chain(120..140) {
                b[y * W + x] = 50;
            }
        }
        b
    }

    fn search() -> JawSearch {
        JawSearch {
            max_grey: 90,
            search_px: 20.0,
            border_px: 3.0,
            point_step: 1,
            min_area_px: 100,
        }
    }

    /// The predicted outlines, the right finger first, both a few pixels off.
    fn predicted() -> [Vec<[f64; 2]>; 2] {
        let finger = |x: f64| vec![[x, 45.0], [x + 20.0, 45.0], [x + 20.0, 160.0], [x, 160.0]];
        [finger(124.0), finger(44.0)]
    }

    fn grey(b: &[u8]) -> Grey<'_> {
        Grey {
            width: W,
            height: H,
            bytes: b,
        }
    }

    #[test]
    fn a_finger_s_edges_lie_halfway_between_its_pixels_and_the_background() {
        let b = image();
        let pts = finger_edges(&grey(&b), &predicted(), &[], &search()).unwrap();
        assert!(pts.len() > 400, "{}", pts.len());
        for (finger, p) in &pts {
            let (left, right) = if *finger == 0 {
                (119.5, 139.5)
            } else {
                (39.5, 59.5)
            };
            let on_side = (p[0] - left).abs() < 1e-9 || (p[0] - right).abs() < 1e-9;
            let on_tip = (p[1] - 39.5).abs() < 1e-9 && p[0] > left && p[0] < right;
            assert!(on_side || on_tip, "finger {finger}: {p:?}");
            assert!(
                p[1] <= (H - 1) as f64 - 3.0,
                "none at the image's edge: {p:?}"
            );
        }
    }

    #[test]
    fn no_finger_or_one_joined_to_something_dark_gives_nothing_and_the_squares_are_left_out() {
        let blank = vec![130u8; W * H];
        assert!(finger_edges(&grey(&blank), &predicted(), &[], &search()).is_none());
        // The board's squares over the fingers' tips: no tip points, the sides below remain.
        let b = image();
        let squares = vec![[0.0, 0.0], [200.0, 0.0], [200.0, 60.0], [0.0, 60.0]];
        let pts = finger_edges(&grey(&b), &predicted(), &squares, &search()).unwrap();
        assert!(pts.len() > 200, "{}", pts.len());
        assert!(pts.iter().all(|(_, p)| p[1] > 60.0 + 3.0 - 1.0), "{pts:?}");
        // A dark band joining a finger to the search window's edge: not cleanly a finger.
        let mut joined = image();
        for x in 0..W {
            joined[100 * W + x] = 40;
        }
        assert!(finger_edges(&grey(&joined), &predicted(), &[], &search()).is_none());
    }
}
