//! Where the arm goes to pick a cube and to drop it in its bin: the tool targets, their IK
//! candidates (steepest approach first) and the wrist roll that squares the jaws to the cube.
//!
//! Every pick on this board is tilted (its near edge is beyond a vertical approach), so the tool
//! target is the cube's centre moved back along the approach by the pad depth, not a fixed pick
//! height. The approach depends on the target and the target on the approach: a few rounds of
//! "solve, then move the target back along the new approach" settle it.

use super::observe::Sighting;
use crate::config::{Config, Correction, Motion, Pick};
use crate::joint::ArmJointsDeg;
use crate::joint::Joint;
use crate::kinematics::{
    Arm, Payload, apply_corrections, compensate_sag, wrap_deg, wrap_quarter_deg,
};
use crate::servo::timed::fastest_s;
use crate::servo::{Gate, Target};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// Rounds of target refinement; each moves the target by far less than a millimetre after the
/// second on this arm.
const REFINE_ROUNDS: usize = 8;
/// The target has settled when a round moves it less than this, mm.
const SETTLED_MM: f64 = 0.05;
/// Search grid of the drop points around a bin point the servos cannot reach: ring spacing,
/// mm, and points per ring.
const DROP_RING_STEP_MM: f64 = 5.0;
const DROP_RING_POINTS: usize = 16;

/// Which IK candidate a waypoint uses, and how the IK was asked (so that the console can show
/// the same candidate table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkChoice {
    /// Index of the candidate (as `visarm ik` lists them for the same question).
    pub index: usize,
    /// The approach pitch the IK was asked for; `None`: the whole sweep.
    pub asked_pitch_deg: Option<f64>,
}

/// One place the tool goes.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    pub joints_deg: ArmJointsDeg,
    pub tool_mm: [f64; 3],
    /// The IK candidate used.
    pub candidate: Option<IkChoice>,
    /// Approach below horizontal, deg.
    pub pitch_deg: f64,
}

/// What makes one route better than another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RouteCost {
    /// The summed change of the arm joints (the original firmware moves them one after
    /// another, so its time is their sum).
    #[default]
    Travel,
    /// The slowest joint's time at our firmware's `[firmware]` limits (it moves all joints at
    /// once, so its time is the slowest one's).
    Time,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PickPlan {
    /// Back along the approach, before the straight descent.
    pub above: Waypoint,
    /// The jaw pads around the cube's centre.
    pub grasp: Waypoint,
    /// Out again along the approach, the cube in the jaws.
    pub lift: Waypoint,
    /// The jaw faces vs the cube's faces after the roll search, deg (mod 90).
    pub yaw_error_deg: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PlacePlan {
    pub above: Waypoint,
    pub into: Waypoint,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("{what} at ({:.0}, {:.0}, {:.0}) mm is out of reach", target_mm[0], target_mm[1], target_mm[2])]
    Unreachable {
        what: &'static str,
        target_mm: [f64; 3],
    },
    #[error("no bin for colour {color}")]
    NoBin { color: String },
}

/// The pick and place geometry, from the config.
#[derive(Debug, Clone)]
pub struct Planner {
    arm: Arm,
    /// The safety gate: a waypoint the servos cannot reach with their offsets is no waypoint.
    gate: Gate,
    /// Cube edge (`[vision].cube_size_mm`), mm.
    cube_size_mm: f64,
    /// The camera, and the cube once it is held, loading the shoulder.
    camera: Payload,
    cube: Payload,
    corrections: Vec<Correction>,
    pick: Pick,
    motion: Motion,
    bins: BTreeMap<String, [f64; 3]>,
    cost: RouteCost,
    /// The run's estimate of the joints' errors (base, shoulder, elbow, wrist pitch), deg:
    /// the arm at commanded `q` stands where the model puts `q + joint_error_deg`
    /// ([`super::joint_error`]); zero until learned.
    joint_error_deg: [f64; super::joint_error::FITTED],
}

impl Planner {
    pub fn from_config(config: &Config) -> Planner {
        let p = &config.pick;
        Planner {
            camera: Payload {
                mass_kg: p.camera_mass_g / 1000.0,
                frame: config.camera.mount.frame,
                point_mm: Vector3::from(config.camera.mount.translation_mm),
            },
            cube: Payload {
                mass_kg: p.cube_mass_g / 1000.0,
                frame: 5,
                point_mm: Vector3::new(0.0, 0.0, p.pad_depth_mm),
            },
            arm: Arm::from_config(config),
            gate: Gate::from_config(config),
            cube_size_mm: config.vision.cube_size_mm,
            corrections: config.corrections.clone(),
            pick: config.pick.clone(),
            motion: config.motion.clone(),
            bins: config.bins.clone(),
            cost: RouteCost::Travel,
            joint_error_deg: [0.0; super::joint_error::FITTED],
        }
    }

    /// The run's estimate of the arm's joint errors (base, shoulder, elbow, wrist pitch), deg,
    /// from now on: drops into the bins are commanded that much less, and
    /// [`Planner::joint_error_shift`] says where a pick's first target goes.
    pub fn set_joint_error(&mut self, error_deg: [f64; super::joint_error::FITTED]) {
        self.joint_error_deg = error_deg;
    }

    pub fn joint_error(&self) -> [f64; super::joint_error::FITTED] {
        self.joint_error_deg
    }

    /// Where the model puts the point `in_jaws_mm` of the jaw frame when the open arm
    /// (the camera its load) is commanded to `q`: FK after the shoulder's modelled sag.
    pub fn in_jaws_to_robot(&self, q: &ArmJointsDeg, in_jaws_mm: [f64; 3]) -> [f64; 3] {
        let mut sagged = *q;
        sagged[1] += crate::kinematics::shoulder_sag_deg(
            &self.arm.chain,
            q,
            &[self.camera],
            self.pick.shoulder_compliance_deg_per_kg_m,
        );
        let [x, y, z] = in_jaws_mm;
        let p = self.arm.chain.frames(&sagged)[4]
            * nalgebra::Translation3::new(0.0, 0.0, self.pick.pad_depth_mm)
            * nalgebra::Point3::new(x, y, z);
        [p.x, p.y, p.z]
    }

    /// Chooses routes by `cost` from now on.
    pub fn set_cost(&mut self, cost: RouteCost) {
        self.cost = cost;
    }

    pub fn cost(&self) -> RouteCost {
        self.cost
    }

    /// How much the move from `from` to `q` costs by [`RouteCost`]: deg of summed travel, or
    /// the slowest joint's seconds (then the travel, to break ties).
    fn motion(&self, q: &ArmJointsDeg, from: &ArmJointsDeg) -> f64 {
        match self.cost {
            RouteCost::Travel => motion(q, from),
            RouteCost::Time => {
                let limits = self.gate.timed_limits();
                let slowest = Joint::ARM
                    .iter()
                    .zip(q.iter().zip(from))
                    .map(|(joint, (a, b))| {
                        let ch = self.gate.map().channel(*joint);
                        let d = wrap_deg(a - b).abs();
                        fastest_s(
                            d,
                            f64::from(ch.of(&limits.speed_deg_per_s)),
                            f64::from(ch.of(&limits.accel_deg_per_s2)),
                        )
                    })
                    .fold(0.0, f64::max);
                // 1 s of the slowest joint outweighs any tie-break of travel (under 1e-3 s/deg)
                slowest + motion(q, from) * 1e-6
            }
        }
    }

    /// Where the plan's jaw centre at the grasp (the cube's centre) lies in the jaw frame at its
    /// approach point, mm: (0, 0, approach_mm) when both share the approach; the descent
    /// assumes it (the visual servo's prediction).
    pub fn grasp_in_jaws(&self, plan: &PickPlan) -> [f64; 3] {
        let pads = nalgebra::Translation3::new(0.0, 0.0, self.pick.pad_depth_mm);
        let jaws = |q: &ArmJointsDeg| self.arm.chain.frames(q)[4] * pads;
        let at = jaws(&plan.above.joints_deg).inverse()
            * (jaws(&plan.grasp.joints_deg) * nalgebra::Point3::origin());
        [at.x, at.y, at.z]
    }

    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The way to grasp the cube seen as `sighting`, from the pose `from`.
    pub fn pick(&self, sighting: &Sighting, from: &ArmJointsDeg) -> Result<PickPlan, PlanError> {
        let [x, y, z] = sighting.top_mm;
        let centre = Vector3::new(x, y, z - self.cube_size_mm / 2.0);
        let unreachable = |what| PlanError::Unreachable {
            what,
            target_mm: centre.into(),
        };
        // Start from a vertical approach; refine along the approach each solve gives.
        let mut target = centre + Vector3::z() * self.pick.pad_depth_mm;
        let mut pitch = None;
        let mut solved = None;
        for _ in 0..REFINE_ROUNDS {
            let Some(reach) = self
                .reach(target.into(), pitch, from)
                .or_else(|| self.reach(target.into(), None, from))
            else {
                break;
            };
            let next = centre - reach.approach * self.pick.pad_depth_mm;
            let moved = (next - target).norm();
            pitch = Some(reach.pitch_deg);
            solved = Some(reach);
            if moved < SETTLED_MM {
                break;
            }
            target = next;
        }
        let grasp = solved.ok_or_else(|| unreachable("the cube"))?;
        // The jaw centre must sit on the cube's centre, within a small fraction of the cube.
        let pads = Vector3::from(grasp.tool_mm) + grasp.approach * self.pick.pad_depth_mm;
        if (pads - centre).norm() > self.cube_size_mm / 10.0 {
            return Err(unreachable("the cube"));
        }
        let (roll_deg, yaw_error_deg) = self.square_roll(&grasp.joints_deg, sighting.yaw_deg, from);
        let above_target = Vector3::from(grasp.tool_mm) - grasp.approach * self.pick.approach_mm;
        let above = self
            .reach(above_target.into(), Some(grasp.pitch_deg), from)
            .or_else(|| self.reach(above_target.into(), None, from))
            .ok_or_else(|| unreachable("the approach point"))?;
        // Lift back out along the approach: the way in is clear, and it is the shortest way
        // back towards the survey pose.
        Ok(PickPlan {
            lift: self.finish(above.clone(), roll_deg, Load::CameraAndCube),
            above: self.finish(above, roll_deg, Load::Camera),
            grasp: self.finish(grasp, roll_deg, Load::Camera),
            yaw_error_deg,
        })
    }

    /// The way into the bin for `color`, from `from` (the lift), wrist roll kept: over the bin
    /// point, or when the servos cannot reach it, over the nearest drop point within
    /// `bin_drop_radius_mm` that they can.
    pub fn place(&self, color: &str, from: &ArmJointsDeg) -> Result<PlacePlan, PlanError> {
        let bin = *self.bins.get(color).ok_or_else(|| PlanError::NoBin {
            color: color.to_string(),
        })?;
        let roll = from[4];
        let mut first_error = None;
        for drop in drop_points(bin, self.pick.bin_drop_radius_mm) {
            match self.place_at(drop, from) {
                Ok((above, into)) => {
                    let (above, into) = (
                        self.finish(above, roll, Load::CameraAndCube),
                        self.finish(into, roll, Load::CameraAndCube),
                    );
                    return Ok(PlacePlan {
                        above: self.less_joint_error(above),
                        into: self.less_joint_error(into),
                    });
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        Err(first_error.unwrap_or(PlanError::Unreachable {
            what: "the bin",
            target_mm: bin,
        }))
    }

    /// Above `drop` at transit height, then down to it.
    fn place_at(&self, drop: [f64; 3], from: &ArmJointsDeg) -> Result<(Reach, Reach), PlanError> {
        let [bx, by, bz] = drop;
        let above_target = [bx, by, bz.max(self.motion.transit_z_mm)];
        // Any approach will do over a bin: the one that moves the joints least.
        let above = self
            .reach_nearest(above_target, from)
            .ok_or(PlanError::Unreachable {
                what: "the point above the bin",
                target_mm: above_target,
            })?;
        let into = self
            .reach_nearest(drop, &above.joints_deg)
            .ok_or(PlanError::Unreachable {
                what: "the bin",
                target_mm: drop,
            })?;
        Ok((above, into))
    }

    /// The original's way to a point: the tool point itself goes there (no pad-depth
    /// correction, no sag compensation), with the wrist roll the IK holds.
    pub fn reach_point(&self, target_mm: [f64; 3], from: &ArmJointsDeg) -> Option<Waypoint> {
        let reach = self.reach(target_mm, None, from)?;
        let roll = reach.joints_deg[4];
        Some(self.finish(reach, roll, Load::Uncompensated))
    }

    /// [`Planner::reach_point`] for the bin of `color`.
    pub fn bin_point(&self, color: &str, from: &ArmJointsDeg) -> Option<Waypoint> {
        let bin = *self.bins.get(color)?;
        self.reach_point(bin, from)
    }

    /// The usable IK candidate over the whole pitch sweep that moves the joints least from
    /// `from`.
    fn reach_nearest(&self, target_mm: [f64; 3], from: &ArmJointsDeg) -> Option<Reach> {
        let solution = self.arm.solve(target_mm, None, Some(from));
        let index = self.best_candidate(&solution, |q, _| (self.motion(q, from), 0.0))?;
        self.reach_of(&solution, index, target_mm, None)
    }

    /// Steepest usable IK candidate for a tool point (at `pitch` if given).
    fn reach(&self, target_mm: [f64; 3], pitch: Option<f64>, from: &ArmJointsDeg) -> Option<Reach> {
        let solution = self.arm.solve(target_mm, pitch, Some(from));
        // The IK's choice (steepest, then least motion), unless the servos cannot reach it
        // with their offsets: then the steepest one they can.
        let steep =
            |q: &ArmJointsDeg, pitch_deg: f64| ((pitch_deg - 90.0).abs(), self.motion(q, from));
        // By time, the steepest candidates are ranked by the slowest joint, not the IK's travel.
        let by_travel = self.cost == RouteCost::Travel;
        let chosen = solution
            .chosen
            .filter(|_| by_travel)
            .filter(|&i| {
                solution
                    .candidates
                    .get(i)
                    .and_then(|c| c.joints_deg)
                    .is_some_and(|q| self.servos_reach(&q))
            })
            .or_else(|| self.best_candidate(&solution, |q, p| steep(q, p)))?;
        self.reach_of(&solution, chosen, target_mm, pitch)
    }

    /// Whether the gate would accept these joint angles (soft limits, and the firmware's range
    /// after each joint's offset).
    fn servos_reach(&self, q: &ArmJointsDeg) -> bool {
        self.gate
            .check_target(&Target {
                joints_deg: *q,
                gripper_deg: None,
            })
            .is_ok()
    }

    /// The usable, servo-reachable candidate that `key` ranks first.
    fn best_candidate(
        &self,
        solution: &crate::kinematics::IkSolution,
        key: impl Fn(&ArmJointsDeg, f64) -> (f64, f64),
    ) -> Option<usize> {
        solution
            .candidates
            .iter()
            .enumerate()
            .filter(|(_, c)| c.is_usable())
            .filter_map(|(i, c)| c.joints_deg.map(|q| (i, key(&q, c.pitch_deg), q)))
            .filter(|(_, _, q)| self.servos_reach(q))
            .min_by(|a, b| a.1.0.total_cmp(&b.1.0).then(a.1.1.total_cmp(&b.1.1)))
            .map(|(i, _, _)| i)
    }

    fn reach_of(
        &self,
        solution: &crate::kinematics::IkSolution,
        index: usize,
        target_mm: [f64; 3],
        asked_pitch_deg: Option<f64>,
    ) -> Option<Reach> {
        let candidate = solution.candidates.get(index)?;
        let joints_deg = candidate.joints_deg?;
        let tool = self.arm.chain.tool(&joints_deg);
        Some(Reach {
            joints_deg,
            tool_mm: target_mm,
            approach: tool.approach,
            pitch_deg: candidate.pitch_deg,
            candidate: IkChoice {
                index,
                asked_pitch_deg,
            },
        })
    }

    /// The wrist roll (within its limits) that turns the jaws' closing axis, seen from above,
    /// onto one of the cube's face normals; the smallest turn from `from` among the best.
    /// Returns the roll and the remaining misalignment, deg (mod 90).
    fn square_roll(&self, q: &ArmJointsDeg, yaw_deg: f64, from: &ArmJointsDeg) -> (f64, f64) {
        let (lo, hi) = self.arm.limits_deg[4];
        let step = self.pick.roll_step_deg;
        let steps = ((hi - lo) / step).floor() as usize;
        let misalignment = |roll: f64| {
            let mut qr = *q;
            qr[4] = roll;
            let frame = self.arm.chain.frames(&qr)[4];
            let closing = frame.rotation * Vector3::y();
            let seen_from_above = closing.y.atan2(closing.x).to_degrees();
            wrap_quarter_deg(seen_from_above - yaw_deg)
        };
        let samples: Vec<(f64, f64)> = (0..=steps)
            .map(|k| {
                let roll = lo + k as f64 * step;
                (roll, misalignment(roll))
            })
            .collect();
        let best = samples
            .iter()
            .map(|(_, e)| e.abs())
            .fold(f64::INFINITY, f64::min);
        samples
            .into_iter()
            .filter(|(_, e)| e.abs() <= best + step)
            .min_by(|a, b| {
                wrap_deg(a.0 - from[4])
                    .abs()
                    .total_cmp(&wrap_deg(b.0 - from[4]).abs())
            })
            .unwrap_or((q[4], misalignment(q[4])))
    }

    /// `w` commanded the run's estimate of the joint errors less, so that the true arm stands
    /// where the model puts `w` (unless the servos could not reach that: then `w`). Only the
    /// drop into a bin, which no look corrects, is planned so; a pick starts from a target
    /// moved by the same estimate ([`Planner::joint_error_shift`]) and its looks do the rest.
    fn less_joint_error(&self, mut w: Waypoint) -> Waypoint {
        let mut q = w.joints_deg;
        for (a, e) in q.iter_mut().zip(self.joint_error_deg) {
            *a -= e;
        }
        if self.servos_reach(&q) {
            w.joints_deg = q;
        }
        w
    }

    /// Where the run's estimate of the joint errors puts the point `in_jaws_mm` of the jaws at
    /// `q` against the model, robot x, y, z, mm: a pick's first target moves by minus this.
    pub fn joint_error_shift(&self, q: &ArmJointsDeg, in_jaws_mm: [f64; 3]) -> [f64; 3] {
        let mut truly = *q;
        for (a, e) in truly.iter_mut().zip(self.joint_error_deg) {
            *a += e;
        }
        let (t, m) = (
            self.in_jaws_to_robot(&truly, in_jaws_mm),
            self.in_jaws_to_robot(q, in_jaws_mm),
        );
        [t[0] - m[0], t[1] - m[1], t[2] - m[2]]
    }

    /// Sets the roll, aims the shoulder above by the sag its load will cause, and applies the
    /// config's position-dependent corrections.
    fn finish(&self, reach: Reach, roll_deg: f64, load: Load) -> Waypoint {
        let mut q = reach.joints_deg;
        q[4] = roll_deg;
        let load: &[Payload] = match load {
            Load::Uncompensated => &[],
            Load::Camera => &[self.camera],
            Load::CameraAndCube => &[self.camera, self.cube],
        };
        let q = compensate_sag(
            &self.arm.chain,
            &q,
            load,
            self.pick.shoulder_compliance_deg_per_kg_m,
        );
        Waypoint {
            joints_deg: apply_corrections(&self.corrections, reach.tool_mm, q),
            tool_mm: reach.tool_mm,
            candidate: Some(reach.candidate),
            pitch_deg: reach.pitch_deg,
        }
    }
}

/// What loads the shoulder at a waypoint, for the sag compensation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Load {
    Uncompensated,
    Camera,
    CameraAndCube,
}

#[derive(Debug, Clone)]
struct Reach {
    joints_deg: ArmJointsDeg,
    tool_mm: [f64; 3],
    approach: Vector3<f64>,
    pitch_deg: f64,
    candidate: IkChoice,
}

/// Where a cube may be dropped into the bin at `bin`: the point itself, then rings around it
/// out to `radius_mm`, nearest first.
fn drop_points(bin: [f64; 3], radius_mm: f64) -> impl Iterator<Item = [f64; 3]> {
    let rings = (radius_mm / DROP_RING_STEP_MM).floor() as usize;
    let [x, y, z] = bin;
    std::iter::once(bin).chain((1..=rings).flat_map(move |ring| {
        let r = ring as f64 * DROP_RING_STEP_MM;
        (0..DROP_RING_POINTS).map(move |k| {
            let a = std::f64::consts::TAU * k as f64 / DROP_RING_POINTS as f64;
            [x + r * a.cos(), y + r * a.sin(), z]
        })
    }))
}

/// Sum of the arm joints' changes from `from`, deg.
fn motion(q: &ArmJointsDeg, from: &ArmJointsDeg) -> f64 {
    q.iter()
        .zip(from)
        .take(4)
        .map(|(a, b)| wrap_deg(a - b).abs())
        .sum()
}
