//! The visual servo at the approach point (`[sort] visual_servo`): above the cube the wrist
//! camera measures how far the cube lies from where the open jaws are, across the view and in
//! height; beyond `sort.servo.tolerance_mm` across or `height_tolerance_mm` in height the
//! target is moved by what was measured (its height too), the pick planned again
//! through the same planner and gate, and the arm looks again from the new approach point, up
//! to `sort.servo.max_iterations` looks. Within tolerance the jaws descend from where they are;
//! after the last look they descend on its correction (the grasp check judges the result); a
//! look that measures nothing descends as planned. Each look is logged with its numbers.

use super::{Engine, LogKind};
use crate::sort::action::{Action, CubeTag, Purpose};
use crate::sort::failure::{Fault, LookError};
use crate::sort::joint_error::{FitSettings, Sample, fit};
use crate::sort::observe::{AlignExpectation, AlignMeasure, Sighting};
use crate::sort::plan::PickPlan;

/// The grasp under way between its looks.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Aligning {
    /// The cube as the survey saw it.
    sighting: Sighting,
    /// The correction of its position so far, robot x, y and z, mm.
    shift_mm: [f64; 3],
}

impl Engine {
    /// To the approach point of `plan`, settle, look (look number `look` of this grasp).
    pub(super) fn queue_align(
        &mut self,
        cube: &CubeTag,
        sighting: &Sighting,
        plan: &PickPlan,
        shift_mm: [f64; 3],
        look: u32,
    ) {
        let me = sighting.top_mm;
        let others_mm = self
            .cubes
            .on_board()
            .into_iter()
            .filter(|s| s.color == sighting.color)
            .map(|s| {
                [
                    s.top_mm[0] - me[0],
                    s.top_mm[1] - me[1],
                    s.top_mm[2] - me[2],
                ]
            })
            .filter(|d| d[0].hypot(d[1]) > self.match_radius_mm / 4.0)
            .collect();
        self.push_move(
            &plan.above,
            self.open_deg,
            Purpose::AbovePick { cube: cube.clone() },
        );
        self.queue.push_back(Action::Wait { ms: self.settle_ms });
        self.queue.push_back(Action::Align {
            cube: cube.clone(),
            expected: AlignExpectation {
                color: cube.color.clone(),
                joints_deg: plan.above.joints_deg,
                yaw_deg: sighting.yaw_deg,
                cube_in_jaws_mm: self.planner.grasp_in_jaws(plan),
                others_mm,
            },
            look,
        });
        self.pick = Some(plan.clone());
        self.aligning = Some(Aligning {
            sighting: sighting.clone(),
            shift_mm,
        });
    }

    /// What the look `look` at `cube` measured (or why it measured nothing): descend, or
    /// correct and look again.
    pub(super) fn aligned(
        &mut self,
        cube: &CubeTag,
        look: u32,
        measured: Result<&AlignMeasure, &LookError>,
    ) {
        self.align_looks += 1;
        let (Some(state), Some(plan)) = (self.aligning.clone(), self.pick.clone()) else {
            self.fault(Fault::NoGraspUnderWay { cube: cube.clone() });
            return;
        };
        let (tolerance, height_tolerance) =
            (self.servo.tolerance_mm, self.servo.height_tolerance_mm);
        let m = match measured {
            Ok(m) => m,
            Err(why) => {
                self.say(
                    LogKind::Retry,
                    format!("{cube}: visual servo look {look}: {why}; descending as planned"),
                );
                self.descend_aligned(cube, &plan);
                return;
            }
        };
        if m.jaws_seen && self.servo.learn_joints {
            let [x, y, top] = state.sighting.top_mm;
            self.joint_samples.push(Sample {
                joints_deg: plan.above.joints_deg,
                in_jaws_mm: self.planner.grasp_in_jaws(&plan),
                true_mm: [
                    x - m.shift_mm[0],
                    y - m.shift_mm[1],
                    top - self.cube_mm / 2.0 - m.shift_mm[2],
                ],
            });
        }
        let [dx, dy, dz] = m.shift_mm;
        let off = dx.hypot(dy);
        let numbers = format!(
            "off by ({dx:+.1}, {dy:+.1}) mm = {off:.1} mm across, {dz:+.1} mm in height ({})",
            m.detail
        );
        let limits = format!("{tolerance:.1} mm across, {height_tolerance:.1} mm in height");
        if off <= tolerance && dz.abs() <= height_tolerance {
            self.say(
                LogKind::Grasp,
                format!("{cube}: visual servo look {look}: {numbers}, within {limits}; descending"),
            );
            self.descend_aligned(cube, &plan);
            return;
        }
        let shift = [
            state.shift_mm[0] + dx,
            state.shift_mm[1] + dy,
            state.shift_mm[2] + dz,
        ];
        let mut corrected = state.sighting.clone();
        for (t, d) in corrected.top_mm.iter_mut().zip(shift) {
            *t += d;
        }
        let replanned = self.planner.pick(&corrected, &self.pose_deg);
        let max = self.servo.max_iterations;
        let moved = format!(
            "target moved ({:+.1}, {:+.1}, {:+.1}) mm in all",
            shift[0], shift[1], shift[2]
        );
        match replanned {
            Err(e) => {
                self.say(
                    LogKind::Retry,
                    format!(
                        "{cube}: visual servo look {look}: {numbers}; the corrected target is \
                         not reachable ({e}); descending as planned"
                    ),
                );
                self.descend_aligned(cube, &plan);
            }
            Ok(p) if look < max => {
                self.say(
                    LogKind::Retry,
                    format!(
                        "{cube}: visual servo look {look} of {max}: {numbers}, beyond \
                         {limits}; {moved}; looking again"
                    ),
                );
                self.queue_align(cube, &state.sighting, &p, shift, look + 1);
            }
            Ok(p) => {
                self.say(
                    LogKind::Retry,
                    format!(
                        "{cube}: visual servo look {look} of {max}: still {numbers}, beyond \
                         {limits}; {moved}; descending on it (no more looks)"
                    ),
                );
                self.descend_aligned(cube, &p);
            }
        }
    }

    /// The pick of `sighting` the first look starts from: the model's `plan`, or with the
    /// run's estimate of the joint errors, the plan of a target moved by minus where that
    /// estimate puts the jaws against the model (and that move, the correction so far).
    pub(super) fn learned_start(
        &self,
        sighting: &Sighting,
        plan: PickPlan,
    ) -> (PickPlan, [f64; 3]) {
        if !self.servo.learn_joints || self.joint_samples.is_empty() {
            return (plan, [0.0; 3]);
        }
        let e = self
            .planner
            .joint_error_shift(&plan.above.joints_deg, self.planner.grasp_in_jaws(&plan));
        let shift = [-e[0], -e[1], -e[2]];
        let mut moved = sighting.clone();
        for (t, d) in moved.top_mm.iter_mut().zip(shift) {
            *t += d;
        }
        match self.planner.pick(&moved, &self.queued_pose()) {
            Ok(p) => (p, shift),
            Err(_) => (plan, [0.0; 3]),
        }
    }

    fn descend_aligned(&mut self, cube: &CubeTag, plan: &PickPlan) {
        self.aligned_grasps += 1;
        self.queue_descent(cube, plan, None);
        self.learn_joint_errors();
    }

    /// Refits the run's estimate of the joint errors to its looks so far (between grasps: the
    /// descent just queued keeps the plan its looks corrected); the drop into the bin and the
    /// next approach are planned with it.
    fn learn_joint_errors(&mut self) {
        if !self.servo.learn_joints || self.joint_samples.is_empty() {
            return;
        }
        let settings = FitSettings {
            sigma_mm: self.servo.learn_sigma_mm,
            height_sigma_ratio: self.servo.learn_height_ratio,
            prior_deg: self.servo.learn_prior_deg,
            max_weight_looks: self.servo.learn_max_looks,
        };
        let planner = &self.planner;
        let fitted = fit(&self.joint_samples, &settings, |q, in_jaws| {
            planner.in_jaws_to_robot(q, in_jaws)
        });
        if let Some(error) = fitted {
            self.planner.set_joint_error(error);
            let [b, s, e, p] = error;
            self.say(
                LogKind::Info,
                format!(
                    "visual servo: joint errors fitted to {} look(s): base {b:+.2}, shoulder \
                     {s:+.2}, elbow {e:+.2}, wrist pitch {p:+.2} deg; the drops into the bins \
                     and the next approach allow for them",
                    self.joint_samples.len()
                ),
            );
        }
    }
}
