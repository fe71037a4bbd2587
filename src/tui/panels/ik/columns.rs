//! Which columns of the IK table fit the panel's width, and each cell in the form that fits:
//! the branch and the verdict are abbreviated before a column is dropped, the FK error goes
//! first (the verdict says "FK mismatch" when it matters), then the pitch. Nothing is cut
//! mid-word.

use crate::joint::Joint;
use crate::kinematics::{BaseBranch, Branch, ElbowBranch, IkCandidate, Rejection};

/// The shortest the verdict column may be: "q4 limit".
const VERDICT_MIN: u16 = 8;
/// The verdict's room that keeps the full layout (long branch names, the FK error).
const FULL_VERDICT_MIN: u16 = 12;

/// One row of the table as text, before it is styled.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub long_branch: bool,
    pub pitch: bool,
    pub err: bool,
    pub index_width: u16,
    /// Room left for the verdict, cells.
    pub verdict_width: u16,
}

impl Layout {
    /// The widest layout that leaves the verdict at least its shortest form in `width` cells.
    pub fn for_width(width: u16) -> Layout {
        let candidates = [
            (true, true, true, 3),
            (false, true, true, 2),
            (false, true, false, 2),
            (false, false, false, 2),
        ];
        let layouts = candidates.map(|(long_branch, pitch, err, index_width)| {
            let mut l = Layout {
                long_branch,
                pitch,
                err,
                index_width,
                verdict_width: 0,
            };
            l.verdict_width = width.saturating_sub(l.fixed_width());
            l
        });
        let [full, ..] = &layouts;
        // The full layout while the verdict keeps room for "out of reach" beside it.
        if full.verdict_width >= FULL_VERDICT_MIN {
            return full.clone();
        }
        layouts
            .iter()
            .skip(1)
            .find(|l| l.verdict_width >= VERDICT_MIN)
            .or(layouts.last())
            .cloned()
            .unwrap_or_else(|| full.clone())
    }

    /// The column widths, without the verdict's.
    pub fn widths(&self) -> Vec<u16> {
        let mut w = vec![1, self.index_width, self.branch_width()];
        if self.pitch {
            w.push(6);
        }
        w.extend([6, 6, 6, 6]);
        if self.err {
            w.push(6);
        }
        w
    }

    fn branch_width(&self) -> u16 {
        if self.long_branch { 16 } else { 4 }
    }

    /// Every fixed column and one space after each.
    fn fixed_width(&self) -> u16 {
        self.widths().iter().map(|w| w + 1).sum()
    }

    pub fn header(&self) -> Vec<&'static str> {
        let mut h = vec!["", "#", if self.long_branch { "branch" } else { "br." }];
        if self.pitch {
            h.push("pitch");
        }
        h.extend(["q1", "q2", "q3", "q4"]);
        if self.err {
            h.push("err mm");
        }
        h.push("verdict");
        h
    }

    /// The cells of one candidate after the chosen marker.
    pub fn cells(&self, index: usize, c: &IkCandidate) -> Vec<String> {
        let q = |k: usize| {
            c.joints_deg
                .and_then(|q| q.get(k).copied())
                .map_or_else(|| "-".to_string(), |v| format!("{v:.1}"))
        };
        let mut cells = vec![index.to_string(), self.branch(&c.branch)];
        if self.pitch {
            cells.push(format!("{:.2}", c.pitch_deg));
        }
        cells.extend((0..4).map(q));
        if self.err {
            cells.push(
                c.fk_error_mm
                    .map_or_else(|| "-".to_string(), |e| format!("{e:.3}")),
            );
        }
        cells.push(verdict(
            c.rejected.as_ref(),
            usize::from(self.verdict_width),
        ));
        cells
    }

    fn branch(&self, b: &Branch) -> String {
        if self.long_branch {
            return b.to_string();
        }
        let base = match b.base {
            BaseBranch::Front => "F",
            BaseBranch::Back => "B",
        };
        let elbow = match b.elbow {
            ElbowBranch::Up => "up",
            ElbowBranch::Down => "dn",
        };
        format!("{base}/{elbow}")
    }
}

/// The longest form of the verdict that fits `width`: the whole reason, its kind
/// ("wrist_pitch limit"), or its short kind ("q4 limit", "reach", "FK").
pub fn verdict(rejected: Option<&Rejection>, width: usize) -> String {
    let Some(r) = rejected else {
        return "ok".to_string();
    };
    let short = match r {
        Rejection::OutOfReach { .. } => "reach".to_string(),
        Rejection::JointLimit { joint, .. } => format!("{} limit", column(*joint)),
        Rejection::FkMismatch { .. } => "FK".to_string(),
    };
    [r.to_string(), r.kind()]
        .into_iter()
        .find(|form| form.chars().count() <= width)
        .unwrap_or(short)
}

/// The table's name for a joint: q1..q5 (the gripper has no column).
fn column(joint: Joint) -> String {
    Joint::ARM
        .iter()
        .position(|j| *j == joint)
        .map_or_else(|| joint.to_string(), |i| format!("q{}", i + 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_layout_fits_its_width_and_keeps_the_joints() {
        for width in 46..=140 {
            let l = Layout::for_width(width);
            assert!(
                l.fixed_width() + l.verdict_width <= width.max(l.fixed_width()),
                "{width}: {l:?}"
            );
            assert!(l.verdict_width >= VERDICT_MIN, "{width}: {l:?}");
            assert_eq!(l.header().len(), l.widths().len() + 1, "{width}");
            let h = l.header();
            assert!(["q1", "q2", "q3", "q4"].iter().all(|q| h.contains(q)));
        }
        assert!(Layout::for_width(98).long_branch);
        // 80x24: the IK tab is 78 cells inside its border.
        assert!(Layout::for_width(78).long_branch && Layout::for_width(78).err);
        // 120x40: the IK panel is half the screen, 58 cells inside its border.
        let l = Layout::for_width(58);
        assert!(!l.long_branch && !l.err && l.pitch, "{l:?}");
    }

    #[test]
    fn a_verdict_is_abbreviated_never_cut() {
        let r = Rejection::JointLimit {
            joint: Joint::WristPitch,
            angle_deg: 95.0,
            min_deg: -90.0,
            max_deg: 90.0,
        };
        assert!(verdict(Some(&r), 80).contains("outside its limits"));
        assert_eq!(verdict(Some(&r), 17), "wrist_pitch limit");
        assert_eq!(verdict(Some(&r), 10), "q4 limit");
        let far = Rejection::OutOfReach {
            wrist_distance_mm: 400.0,
            min_mm: 10.0,
            max_mm: 300.0,
        };
        assert_eq!(verdict(Some(&far), 12), "out of reach");
        assert_eq!(verdict(Some(&far), 8), "reach");
        assert_eq!(verdict(None, 8), "ok");
    }
}
