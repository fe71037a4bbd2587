//! Analytic inverse kinematics returning every candidate with its verdict.
//!
//! The base turns the arm's plane towards the target (or away from it, reaching over the back);
//! in that plane shoulder, elbow and wrist pitch form a planar three-link chain whose last link
//! (the 25 mm bracket plus the 155 mm gripper) is fixed by the approach pitch. For a given pitch
//! the wrist centre follows, and the law of cosines gives the elbow up and down solutions.
//! Without a pitch the whole configured range is swept and the steepest feasible approach is
//! refined by bisection, because the board's far corners only allow tilted approaches.

use super::fk::{DhChain, wrap_deg};
use crate::config::{Config, IkSettings};
use crate::joint::{ArmJointsDeg, Joint};
use nalgebra::Vector3;
use serde::Serialize;
use std::fmt;

/// How far beyond +-1 the elbow's cosine may round at full stretch or fully folded.
const COS_EPSILON: f64 = 1e-12;
/// Joint angles this close outside a soft limit are taken as on it, deg.
const LIMIT_EPSILON_DEG: f64 = 1e-9;
/// A sweep range this close to a whole number of steps counts as whole, in steps.
const PITCH_EPSILON_STEPS: f64 = 1e-9;

/// Everything the IK needs from the config.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    pub chain: DhChain,
    /// Soft limits of q1..q5, deg.
    pub limits_deg: [(f64, f64); 5],
    pub ik: IkSettings,
    pub home_deg: ArmJointsDeg,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BaseBranch {
    /// The arm's plane faces the target.
    Front,
    /// The base turned half a turn; the arm reaches backwards over its own base.
    Back,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ElbowBranch {
    Up,
    Down,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Branch {
    pub base: BaseBranch,
    pub elbow: ElbowBranch,
}

impl fmt::Display for Branch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let base = match self.base {
            BaseBranch::Front => "front",
            BaseBranch::Back => "back",
        };
        let elbow = match self.elbow {
            ElbowBranch::Up => "elbow-up",
            ElbowBranch::Down => "elbow-down",
        };
        write!(f, "{base}/{elbow}")
    }
}

/// Why a candidate cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// The wrist centre is farther from (or nearer to) the shoulder than the two links span.
    OutOfReach {
        wrist_distance_mm: f64,
        min_mm: f64,
        max_mm: f64,
    },
    JointLimit {
        joint: Joint,
        angle_deg: f64,
        min_deg: f64,
        max_deg: f64,
    },
    FkMismatch {
        error_mm: f64,
        tolerance_mm: f64,
    },
}

use crate::number_text::fixed;

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejection::OutOfReach {
                wrist_distance_mm,
                min_mm,
                max_mm,
            } => write!(
                f,
                "out of reach: wrist centre {} mm from the shoulder, links span {min_mm:.1}..{max_mm:.1} mm",
                fixed(*wrist_distance_mm, 1)
            ),
            Rejection::JointLimit {
                joint,
                angle_deg,
                min_deg,
                max_deg,
            } => {
                write!(
                    f,
                    "{joint} {} deg outside its limits {min_deg}..{max_deg} deg",
                    fixed(*angle_deg, 1)
                )
            }
            Rejection::FkMismatch {
                error_mm,
                tolerance_mm,
            } => {
                write!(
                    f,
                    "FK check misses the target by {error_mm:.3} mm (tolerance {tolerance_mm} mm)"
                )
            }
        }
    }
}

impl Rejection {
    /// The kind of rejection without its numbers, for grouping (`shoulder limit`).
    pub fn kind(&self) -> String {
        match self {
            Rejection::OutOfReach { .. } => "out of reach".to_string(),
            Rejection::JointLimit { joint, .. } => format!("{joint} limit"),
            Rejection::FkMismatch { .. } => "FK mismatch".to_string(),
        }
    }
}

/// One IK solution for one branch and pitch, with the verdict of its FK check.
#[derive(Debug, Clone, PartialEq)]
pub struct IkCandidate {
    /// q1..q5 in degrees; `None` when the target is out of reach for this branch and pitch.
    pub joints_deg: Option<ArmJointsDeg>,
    /// Approach angle below horizontal, deg: 90 is straight down, above 90 leans back.
    pub pitch_deg: f64,
    pub branch: Branch,
    pub fk_error_mm: Option<f64>,
    pub within_limits: bool,
    pub rejected: Option<Rejection>,
}

impl IkCandidate {
    pub fn is_usable(&self) -> bool {
        self.rejected.is_none()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    pub target_mm: [f64; 3],
    pub candidates: Vec<IkCandidate>,
    /// Index of the chosen candidate; `None` when the target is unreachable.
    pub chosen: Option<usize>,
}

impl IkSolution {
    pub fn chosen_candidate(&self) -> Option<&IkCandidate> {
        self.chosen.and_then(|i| self.candidates.get(i))
    }
}

/// The planar geometry taken from the DH table.
struct Planar {
    shoulder_height_mm: f64,
    upper_arm_mm: f64,
    forearm_mm: f64,
    bracket_mm: f64,
    gripper_mm: f64,
}

impl Arm {
    pub fn from_config(config: &Config) -> Arm {
        let limits_deg = Joint::ARM.map(|j| {
            let jc = config.joints.get(j);
            (jc.min_deg, jc.max_deg)
        });
        Arm {
            chain: DhChain { rows: config.dh },
            limits_deg,
            ik: config.ik.clone(),
            home_deg: config.poses.home_deg,
        }
    }

    fn planar(&self) -> Planar {
        let r = &self.chain.rows;
        Planar {
            shoulder_height_mm: r[0].d_mm,
            upper_arm_mm: r[1].a_mm,
            forearm_mm: r[2].a_mm,
            bracket_mm: r[3].a_mm,
            gripper_mm: r[4].d_mm,
        }
    }

    /// The first joint outside its soft limits, if any.
    pub fn limit_violation(&self, q: &ArmJointsDeg) -> Option<Rejection> {
        Joint::ARM.into_iter().zip(q).zip(self.limits_deg).find_map(
            |((joint, &angle_deg), (min_deg, max_deg))| {
                (!(min_deg..=max_deg).contains(&angle_deg)).then_some(Rejection::JointLimit {
                    joint,
                    angle_deg,
                    min_deg,
                    max_deg,
                })
            },
        )
    }

    /// Every candidate for the tool point `target_mm`: at the given approach `pitch_deg`, or over
    /// the configured sweep. `from` is the current pose for the smallest-motion tie-break.
    pub fn solve(
        &self,
        target_mm: [f64; 3],
        pitch_deg: Option<f64>,
        from: Option<&ArmJointsDeg>,
    ) -> IkSolution {
        let from = from.copied().unwrap_or(self.home_deg);
        let mut candidates = Vec::new();
        match pitch_deg {
            Some(p) => self.candidates_at(target_mm, p, &mut candidates),
            None => {
                for p in self.swept_pitches() {
                    self.candidates_at(target_mm, p, &mut candidates);
                }
            }
        }
        let mut chosen = choose(&candidates, &from);
        if pitch_deg.is_none()
            && let Some(best) = chosen
            && let Some(refined) = candidates
                .get(best)
                .and_then(|c| self.refine_towards_vertical(target_mm, c))
        {
            candidates.push(refined);
            chosen = Some(candidates.len() - 1);
        }
        IkSolution {
            target_mm,
            candidates,
            chosen,
        }
    }

    /// The swept pitches: from `pitch_min_deg` in steps of `pitch_step_deg`, always ending on
    /// `pitch_max_deg` itself (a step that does not divide the range would skip the steep end).
    pub fn swept_pitches(&self) -> impl Iterator<Item = f64> + use<> {
        let (min, max, step) = (
            self.ik.pitch_min_deg,
            self.ik.pitch_max_deg,
            self.ik.pitch_step_deg,
        );
        // Validation bounds the step to 0.1..30 deg and the range to 270 deg: at most 2701.
        let inner = ((max - min) / step - PITCH_EPSILON_STEPS).ceil().max(0.0) as u32;
        (0..inner)
            .map(move |k| min + f64::from(k) * step)
            .chain(std::iter::once(max))
    }

    /// Angles within [`LIMIT_EPSILON_DEG`] outside a soft limit are rounding, not a violation:
    /// they are moved onto the limit so that the gate sees the same value the IK accepted.
    fn snap_to_limits(&self, q: &mut ArmJointsDeg) {
        for (angle, (min, max)) in q.iter_mut().zip(self.limits_deg) {
            if *angle < min && min - *angle <= LIMIT_EPSILON_DEG {
                *angle = min;
            } else if *angle > max && *angle - max <= LIMIT_EPSILON_DEG {
                *angle = max;
            }
        }
    }

    /// The four branch candidates at one pitch, appended to `out`.
    fn candidates_at(&self, target_mm: [f64; 3], pitch_deg: f64, out: &mut Vec<IkCandidate>) {
        for base in [BaseBranch::Front, BaseBranch::Back] {
            for elbow in [ElbowBranch::Up, ElbowBranch::Down] {
                out.push(self.candidate(target_mm, pitch_deg, Branch { base, elbow }));
            }
        }
    }

    /// Solves one branch at one pitch and checks the result by FK.
    pub fn candidate(&self, target_mm: [f64; 3], pitch_deg: f64, branch: Branch) -> IkCandidate {
        let g = self.planar();
        let [x, y, z] = target_mm;
        let mut theta1 = y.atan2(x);
        if branch.base == BaseBranch::Back {
            theta1 += std::f64::consts::PI;
        }
        // Coordinates in the arm's plane: r along frame 1's x axis, h up from the shoulder.
        let r = x * theta1.cos() + y * theta1.sin();
        let h = z - g.shoulder_height_mm;
        // The approach leans outwards, away from the base axis, whichever way the plane faces.
        let outward = if r < 0.0 { -1.0 } else { 1.0 };
        let pitch = pitch_deg.to_radians();
        let approach = (-pitch.sin()).atan2(outward * pitch.cos());
        let last_link = approach + std::f64::consts::FRAC_PI_2;
        let wr = r - g.gripper_mm * approach.cos() - g.bracket_mm * last_link.cos();
        let wh = h - g.gripper_mm * approach.sin() - g.bracket_mm * last_link.sin();

        let (l2, l3) = (g.upper_arm_mm, g.forearm_mm);
        let distance = wr.hypot(wh);
        let raw_cos = (distance * distance - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
        // At full stretch or fully folded rounding may land a hair beyond +-1.
        let cos_elbow = if (raw_cos.abs() - 1.0) <= COS_EPSILON {
            raw_cos.clamp(-1.0, 1.0)
        } else {
            raw_cos
        };
        let mut candidate = IkCandidate {
            joints_deg: None,
            pitch_deg,
            branch,
            fk_error_mm: None,
            within_limits: false,
            rejected: None,
        };
        if !(-1.0..=1.0).contains(&cos_elbow) {
            candidate.rejected = Some(Rejection::OutOfReach {
                wrist_distance_mm: distance,
                min_mm: (l2 - l3).abs(),
                max_mm: l2 + l3,
            });
            return candidate;
        }
        // The two signs of the elbow angle put the elbow on either side of the shoulder-wrist
        // line; the branch takes the one farther on its side. At full stretch or fully folded
        // both lie on the line (up to rounding) and coincide, so either is the answer.
        let solve = |sign: f64| {
            let rel = sign * cos_elbow.acos();
            let a = wh.atan2(wr) - (l3 * rel.sin()).atan2(l2 + l3 * rel.cos());
            let (er, eh) = (l2 * a.cos(), l2 * a.sin());
            let side = (wr * eh - wh * er) * if wr < 0.0 { -1.0 } else { 1.0 };
            (a, rel, side)
        };
        let (plus, minus) = (solve(1.0), solve(-1.0));
        let up = if plus.2 >= minus.2 { plus } else { minus };
        let down = if plus.2 >= minus.2 { minus } else { plus };
        let (theta2, theta3, _) = match branch.elbow {
            ElbowBranch::Up => up,
            ElbowBranch::Down => down,
        };
        let theta4 = last_link - theta2 - theta3;
        let c = &self.chain;
        let [base, shoulder, elbow, wrist_pitch, _] = &c.rows;
        let mut q = [
            base.joint_deg(theta1),
            shoulder.joint_deg(theta2),
            elbow.joint_deg(theta3),
            wrist_pitch.joint_deg(theta4),
            self.ik.wrist_roll_deg,
        ];
        self.snap_to_limits(&mut q);
        let reached = c.tool(&q).position_mm;
        let error = (reached - Vector3::from(target_mm)).norm();
        let limit = self.limit_violation(&q);
        candidate.joints_deg = Some(q);
        candidate.fk_error_mm = Some(error);
        candidate.within_limits = limit.is_none();
        candidate.rejected = if error >= self.ik.fk_tolerance_mm {
            Some(Rejection::FkMismatch {
                error_mm: error,
                tolerance_mm: self.ik.fk_tolerance_mm,
            })
        } else {
            limit
        };
        candidate
    }

    /// Bisects between the best swept pitch and its infeasible neighbour nearer to vertical, on
    /// the same branch, to find the steepest feasible approach within 0.01 deg.
    fn refine_towards_vertical(
        &self,
        target_mm: [f64; 3],
        best: &IkCandidate,
    ) -> Option<IkCandidate> {
        let toward = if best.pitch_deg < 90.0 { 1.0 } else { -1.0 };
        let step = self.ik.pitch_step_deg.min((90.0 - best.pitch_deg).abs());
        let bad =
            (best.pitch_deg + toward * step).clamp(self.ik.pitch_min_deg, self.ik.pitch_max_deg);
        if bad == best.pitch_deg {
            return None;
        }
        let neighbour = self.candidate(target_mm, bad, best.branch);
        if neighbour.is_usable() {
            // Feasible: only when the step was cut short at exactly 90 deg.
            return Some(neighbour);
        }
        let (mut good, mut bad) = (best.pitch_deg, bad);
        let mut found = None;
        while (bad - good).abs() > 0.01 {
            let mid = 0.5 * (good + bad);
            let c = self.candidate(target_mm, mid, best.branch);
            if c.is_usable() {
                good = mid;
                found = Some(c);
            } else {
                bad = mid;
            }
        }
        found
    }
}

/// The usable candidate whose approach is closest to vertical, then the one that moves the
/// joints least from `from` (sum of absolute joint changes).
fn choose(candidates: &[IkCandidate], from: &ArmJointsDeg) -> Option<usize> {
    let motion = |c: &IkCandidate| {
        c.joints_deg
            .map(|q| {
                q.iter()
                    .zip(from)
                    .map(|(a, b)| wrap_deg(a - b).abs())
                    .sum::<f64>()
            })
            .unwrap_or(f64::INFINITY)
    };
    candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.is_usable())
        .min_by(|(_, a), (_, b)| {
            let steep = |c: &IkCandidate| (c.pitch_deg - 90.0).abs();
            steep(a)
                .total_cmp(&steep(b))
                .then(motion(a).total_cmp(&motion(b)))
        })
        .map(|(i, _)| i)
}
