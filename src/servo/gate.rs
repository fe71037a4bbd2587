//! THE safety gate: every command to the arm passes here, and only here are `SET`s built.
//!
//! In: desired joint angles, the gripper, and the last known servo pose. Out: a [`Plan`] of
//! integer `SET`s, each within the soft limits, the firmware's ±90°, `max_step_deg` per channel
//! and `max_segment_ms` of modelled motion; or a [`Refusal`] that names the joint and the limit.
//! Because the firmware cannot be interrupted mid-`SET`, the longest segment bounds how late an
//! operator's stop takes effect; the plan reports it.
//!
//! Every plan also carries the one timed `MOVE` our firmware gets instead (docs/visarm-firmware.md):
//! the same checks, the targets in tenths of a degree, and a duration no shorter than the
//! slowest channel needs at the `[firmware]` speed and acceleration limits, so the host never
//! asks for more than the config allows, whatever limits the board enforces itself.

use super::codec::{CHANNELS, Channel, ServoDeg, SetCommand};
use super::dialect::MoveCommand;
use super::mapping::ServoMap;
use super::timed::TimedLimits;
use super::timing::set_steps;
use crate::config::Config;
use crate::firmware_limit::FIRMWARE_LIMIT_DEG;
use crate::joint::{ArmJointsDeg, Joint};
use std::fmt;

/// Where the operator wants the arm: DH joints q1..q5 and the gripper (None keeps it as it is).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub joints_deg: ArmJointsDeg,
    pub gripper_deg: Option<f64>,
}

/// Why the gate refused; nothing has been sent.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    NotFinite {
        joint: Joint,
        value_deg: f64,
    },
    OutsideSoftLimits {
        joint: Joint,
        value_deg: f64,
        min_deg: f64,
        max_deg: f64,
    },
    BeyondFirmwareRange {
        joint: Joint,
        servo_deg: f64,
        limit_deg: f64,
    },
    /// Offset and limits leave no integer servo angle for this joint.
    NoIntegerServoAngle {
        joint: Joint,
    },
    /// The pose is unknown (after a reset or a fault); it must be read back first.
    PoseUnknown,
    /// Even 1-degree segments last longer than `max_segment_ms` (a config the validation refuses).
    SegmentTooLong {
        needed_ms: u64,
        max_segment_ms: u64,
    },
    /// A timed move would take longer than our firmware accepts (`[firmware].max_move_ms`).
    MoveTooLong {
        needed_ms: u64,
        max_move_ms: u64,
    },
    /// The arm is further outside a joint's soft limits than one step can bring it back from.
    StartOutsideLimits {
        joint: Joint,
        servo_deg: i32,
        min_servo_deg: i32,
        max_servo_deg: i32,
    },
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::NotFinite { joint, value_deg } => {
                write!(
                    f,
                    "refused by the safety gate: {joint} angle {value_deg} is not a finite number"
                )
            }
            Refusal::OutsideSoftLimits {
                joint,
                value_deg,
                min_deg,
                max_deg,
            } => write!(
                f,
                "refused by the safety gate: {joint} {value_deg} deg is outside its soft limits \
                 {min_deg}..{max_deg} deg (joints.{joint} in the config)"
            ),
            Refusal::BeyondFirmwareRange {
                joint,
                servo_deg,
                limit_deg,
            } => write!(
                f,
                "refused by the safety gate: {joint} needs servo angle {servo_deg:.2} deg, beyond the \
                 firmware's range of ±{limit_deg} deg (check joints.{joint}.offset_deg)"
            ),
            Refusal::NoIntegerServoAngle { joint } => write!(
                f,
                "refused by the safety gate: joints.{joint} limits and offset leave no whole servo degree to command"
            ),
            Refusal::PoseUnknown => write!(
                f,
                "refused by the safety gate: the arm's pose is unknown (after a reset or a fault); \
                 resume the bus first, which reads the pose back"
            ),
            Refusal::SegmentTooLong {
                needed_ms,
                max_segment_ms,
            } => write!(
                f,
                "refused by the safety gate: even the shortest segment needs {needed_ms} ms, more \
                 than safety.max_segment_ms = {max_segment_ms} ms"
            ),
            Refusal::MoveTooLong {
                needed_ms,
                max_move_ms,
            } => write!(
                f,
                "refused by the safety gate: the move needs {needed_ms} ms at the [firmware] limits, \
                 more than firmware.max_move_ms = {max_move_ms} ms"
            ),
            Refusal::StartOutsideLimits {
                joint,
                servo_deg,
                min_servo_deg,
                max_servo_deg,
            } => write!(
                f,
                "refused by the safety gate: {joint} is at servo {servo_deg} deg, outside its soft \
                 limits (servo {min_servo_deg}..{max_servo_deg} deg) by more than one step"
            ),
        }
    }
}

impl std::error::Error for Refusal {}

/// A checked sequence of `SET`s from a known pose. Only the gate makes these.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    from: ServoDeg,
    segments: Vec<SetCommand>,
    segment_ms: Vec<u64>,
    /// The same move for our firmware: one timed `MOVE`.
    timed: MoveCommand,
}

impl Plan {
    /// The pose the plan starts from; the driver refuses a plan made for another pose.
    pub fn from(&self) -> ServoDeg {
        self.from
    }

    pub fn segments(&self) -> &[SetCommand] {
        &self.segments
    }

    /// Modelled motion of each segment at real time, ms.
    pub fn segment_ms(&self) -> &[u64] {
        &self.segment_ms
    }

    /// The final pose (the start when there is nothing to do).
    pub fn target(&self) -> ServoDeg {
        self.segments.last().map_or(self.from, |s| s.servo_deg())
    }

    /// Modelled motion of the whole plan, ms.
    pub fn total_ms(&self) -> u64 {
        self.segment_ms.iter().sum()
    }

    /// Worst case from a stop request to the arm standing still: the longest segment, ms (the
    /// firmware cannot be interrupted mid-`SET`; the driver stops between segments).
    pub fn worst_stop_latency_ms(&self) -> u64 {
        self.segment_ms.iter().copied().max().unwrap_or(0)
    }

    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// The one timed `MOVE` our firmware gets for this plan (no segments).
    pub fn timed(&self) -> &MoveCommand {
        &self.timed
    }
}

/// The one safety gate, built from the config.
#[derive(Debug, Clone)]
pub struct Gate {
    map: ServoMap,
    max_step_deg: i32,
    max_segment_ms: u64,
    step_ms: u64,
    limit_deg: i32,
    /// Allowed integer servo angles per channel, inclusive.
    servo_range: [(i32, i32); CHANNELS],
    /// Allowed servo angles per channel in tenths of a degree, inclusive.
    tenths_range: [(i32, i32); CHANNELS],
    timed: TimedLimits,
    max_move_ms: u64,
}

impl Gate {
    pub fn from_config(config: &Config) -> Self {
        let map = ServoMap::from_config(config);
        let limit_deg = FIRMWARE_LIMIT_DEG;
        let mut servo_range = [(0, -1); CHANNELS];
        let mut tenths_range = [(0, -1); CHANNELS];
        for joint in Joint::ALL {
            let j = map.joint(joint);
            let a = map.servo_from_joint(joint, j.min_deg);
            let b = map.servo_from_joint(joint, j.max_deg);
            const TOLERANCE_DEG: f64 = 1e-9;
            let lo = ((a.min(b) - TOLERANCE_DEG).ceil() as i32).max(-limit_deg);
            let hi = ((a.max(b) + TOLERANCE_DEG).floor() as i32).min(limit_deg);
            *map.channel(joint).slot(&mut servo_range) = (lo, hi);
            let lo_t = (((a.min(b) - TOLERANCE_DEG) * 10.0).ceil() as i32).max(-limit_deg * 10);
            let hi_t = (((a.max(b) + TOLERANCE_DEG) * 10.0).floor() as i32).min(limit_deg * 10);
            *map.channel(joint).slot(&mut tenths_range) = (lo_t, hi_t);
        }
        Gate {
            map,
            max_step_deg: (config.safety.max_step_deg.floor() as i32).max(1),
            max_segment_ms: config.safety.max_segment_ms,
            step_ms: config.serial.step_ms,
            limit_deg,
            servo_range,
            tenths_range,
            timed: TimedLimits::from_config(&config.firmware),
            max_move_ms: config.firmware.max_move_ms,
        }
    }

    /// The limits a timed move keeps to (`[firmware]`).
    pub fn timed_limits(&self) -> &TimedLimits {
        &self.timed
    }

    pub fn map(&self) -> &ServoMap {
        &self.map
    }

    /// Allowed integer servo angles of a channel, inclusive.
    pub fn servo_range(&self, channel: Channel) -> (i32, i32) {
        channel.of(&self.servo_range)
    }

    /// Checks a target that needs no pose (finite, soft limits, firmware range) and gives its
    /// integer servo angles; a target without a gripper angle keeps `current_gripper_servo_deg`.
    fn servo_target(&self, target: &Target, pose: Option<&ServoDeg>) -> Result<ServoDeg, Refusal> {
        self.servo_targets(target, pose).map(|(whole, _)| whole)
    }

    /// [`Gate::servo_target`], and the same angles in tenths of a degree (for a timed move).
    fn servo_targets(
        &self,
        target: &Target,
        pose: Option<&ServoDeg>,
    ) -> Result<(ServoDeg, [i32; CHANNELS]), Refusal> {
        let mut out = [0; CHANNELS];
        let mut tenths = [0; CHANNELS];
        let gripper_channel = self.map.channel(Joint::Gripper);
        // The gripper last, as in `Joint::ALL`: the arm joints are checked first.
        let gripper_deg = || match (target.gripper_deg, pose) {
            (Some(g), _) => Ok(g),
            (None, Some(p)) => Ok(self
                .map
                .joint_from_servo(Joint::Gripper, f64::from(gripper_channel.of(p)))),
            (None, None) => Err(Refusal::PoseUnknown),
        };
        let values = Joint::ARM
            .into_iter()
            .zip(target.joints_deg.map(Ok))
            .chain(std::iter::once_with(|| (Joint::Gripper, gripper_deg())));
        for (joint, value_deg) in values {
            let value_deg = value_deg?;
            let channel = self.map.channel(joint);
            if !value_deg.is_finite() {
                return Err(Refusal::NotFinite { joint, value_deg });
            }
            let j = self.map.joint(joint);
            if value_deg < j.min_deg || value_deg > j.max_deg {
                return Err(Refusal::OutsideSoftLimits {
                    joint,
                    value_deg,
                    min_deg: j.min_deg,
                    max_deg: j.max_deg,
                });
            }
            let servo_deg = self.map.servo_from_joint(joint, value_deg);
            let limit_deg = f64::from(self.limit_deg);
            if servo_deg.abs() > limit_deg {
                return Err(Refusal::BeyondFirmwareRange {
                    joint,
                    servo_deg,
                    limit_deg,
                });
            }
            let (lo, hi) = self.servo_range(channel);
            if lo > hi {
                return Err(Refusal::NoIntegerServoAngle { joint });
            }
            // Rounding may step just past a limit; the nearest whole degree inside wins.
            *channel.slot(&mut out) = (servo_deg.round() as i32).clamp(lo, hi);
            let (lo_t, hi_t) = channel.of(&self.tenths_range);
            *channel.slot(&mut tenths) = ((servo_deg * 10.0).round() as i32).clamp(lo_t, hi_t);
        }
        Ok((out, tenths))
    }

    /// The timed move from `from` to `tenths`: as long as the slowest channel needs at the
    /// `[firmware]` limits for its travel plus half a degree (the pose is known in whole
    /// degrees here, the firmware's own in tenths may be up to half a degree further away).
    fn timed_move(&self, from: &ServoDeg, tenths: [i32; CHANNELS]) -> Result<MoveCommand, Refusal> {
        let mut travel = [0.0; CHANNELS];
        for ((d, f), t) in travel.iter_mut().zip(from).zip(&tenths) {
            *d = (f64::from(*t) / 10.0 - f64::from(*f)).abs() + 0.5;
        }
        let ms = self.timed.duration_ms(&travel);
        if ms > self.max_move_ms {
            return Err(Refusal::MoveTooLong {
                needed_ms: ms,
                max_move_ms: self.max_move_ms,
            });
        }
        Ok(MoveCommand::new(ms, tenths))
    }

    /// Checks what can be checked without the pose: refuse before even opening the port.
    pub fn check_target(&self, target: &Target) -> Result<(), Refusal> {
        let with_gripper = Target {
            gripper_deg: Some(
                target
                    .gripper_deg
                    .unwrap_or(self.map.joint(Joint::Gripper).min_deg),
            ),
            ..*target
        };
        self.servo_target(&with_gripper, None).map(|_| ())
    }

    /// The firmware's own limit for a move from `from` to `to`: one `SET`, no split, ms
    /// (Σ over the channels of (|Δ| + 1) · step_ms). Both give the gripper angle.
    pub fn one_set_ms(&self, from: &Target, to: &Target) -> Result<u64, Refusal> {
        let a = self.servo_target(from, None)?;
        let b = self.servo_target(to, None)?;
        Ok(set_steps(&a, &b, self.limit_deg) * self.step_ms)
    }

    /// Plans a move from `pose` (None: unknown) to `target`.
    pub fn plan(&self, target: &Target, pose: Option<&ServoDeg>) -> Result<Plan, Refusal> {
        let (to, tenths) = self.servo_targets(target, pose)?;
        let from = *pose.ok_or(Refusal::PoseUnknown)?;
        if from.iter().any(|a| a.abs() > self.limit_deg) {
            // A firmware pose is always within ±limit; anything else is not a pose it reported.
            return Err(Refusal::PoseUnknown);
        }
        let timed = self.timed_move(&from, tenths)?;
        let max_delta = to
            .iter()
            .zip(&from)
            .map(|(t, f)| t.abs_diff(*f))
            .max()
            .unwrap_or(0);
        if max_delta == 0 {
            return Ok(Plan {
                from,
                segments: Vec::new(),
                segment_ms: Vec::new(),
                timed,
            });
        }
        let max_step = self.max_step_deg as u32;
        let mut n = max_delta.div_ceil(max_step).max(1);
        loop {
            let segments = self.split(&from, &to, n);
            let segment_ms = self.durations(&from, &segments);
            let fits = segment_ms.iter().all(|&ms| ms <= self.max_segment_ms);
            // With one degree per segment a SET lasts at most 12 steps, which the config
            // validation guarantees fits max_segment_ms: the loop ends by n = max_delta.
            if !fits && n >= max_delta {
                let needed_ms = segment_ms.iter().copied().max().unwrap_or(0);
                return Err(Refusal::SegmentTooLong {
                    needed_ms,
                    max_segment_ms: self.max_segment_ms,
                });
            }
            if fits {
                self.check_steps(&from, &segments)?;
                return Ok(Plan {
                    from,
                    segments: segments.into_iter().map(SetCommand::new).collect(),
                    segment_ms,
                    timed,
                });
            }
            n += 1;
        }
    }

    /// `n` segments on the straight line in servo space, each channel rounded to whole degrees
    /// and kept inside its allowed range.
    fn split(&self, from: &ServoDeg, to: &ServoDeg, n: u32) -> Vec<ServoDeg> {
        (1..=n)
            .map(|k| {
                let mut seg = [0; CHANNELS];
                let lanes = seg.iter_mut().zip(to).zip(from).zip(&self.servo_range);
                for (((out, to), from), (lo, hi)) in lanes {
                    let delta = f64::from(to - from);
                    let v = from + (delta * f64::from(k) / f64::from(n)).round() as i32;
                    *out = v.clamp(*lo, *hi);
                }
                seg
            })
            .collect()
    }

    fn durations(&self, from: &ServoDeg, segments: &[ServoDeg]) -> Vec<u64> {
        let mut prev = *from;
        segments
            .iter()
            .map(|seg| {
                let ms = set_steps(&prev, seg, self.limit_deg) * self.step_ms;
                prev = *seg;
                ms
            })
            .collect()
    }

    /// The clamp into the allowed range can only shorten steps, except when the start lies
    /// outside the range: then the first step must still be within `max_step_deg`.
    fn check_steps(&self, from: &ServoDeg, segments: &[ServoDeg]) -> Result<(), Refusal> {
        let mut prev = *from;
        for seg in segments {
            for channel in Channel::ALL {
                if channel.of(seg).abs_diff(channel.of(&prev)) > self.max_step_deg as u32 {
                    let joint = self.map.joint_on(channel).unwrap_or(Joint::Base);
                    let (lo, hi) = self.servo_range(channel);
                    return Err(Refusal::StartOutsideLimits {
                        joint,
                        servo_deg: channel.of(from),
                        min_servo_deg: lo,
                        max_servo_deg: hi,
                    });
                }
            }
            prev = *seg;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::codec::encode_set;
    use proptest::prelude::*;

    fn config() -> Config {
        crate::config::shipped()
    }

    fn target(q: [f64; 5], g: Option<f64>) -> Target {
        Target {
            joints_deg: q,
            gripper_deg: g,
        }
    }

    #[test]
    fn small_move_is_one_segment() {
        let gate = Gate::from_config(&config());
        let plan = gate
            .plan(
                &target([10.0, 0.0, 0.0, 0.0, -10.0], Some(0.0)),
                Some(&[0; 6]),
            )
            .unwrap();
        assert_eq!(plan.segments().len(), 1);
        assert_eq!(plan.target(), [10, 0, 0, 0, -10, 0]);
        assert_eq!(plan.segment_ms(), &[(11 + 1 + 1 + 1 + 11 + 1) * 49]);
        assert_eq!(plan.worst_stop_latency_ms(), 26 * 49);
    }

    #[test]
    fn long_move_is_split_by_step_and_duration() {
        let gate = Gate::from_config(&config());
        // Base 0 -> 90 and shoulder 0 -> -80: 90 degrees at 25 per step needs 4 segments at least,
        // and 23 + 20 + 6 steps of 49 ms = 2401 ms fits 2500 ms.
        let plan = gate
            .plan(
                &target([90.0, -80.0, 0.0, 0.0, 0.0], Some(0.0)),
                Some(&[0; 6]),
            )
            .unwrap();
        assert_eq!(plan.target(), [90, -80, 0, 0, 0, 0]);
        assert!(plan.segments().len() >= 4);
        assert!(plan.worst_stop_latency_ms() <= 2500);
        // Every channel moving 25 degrees: 6 * 26 steps = 7644 ms: the duration cap decides.
        let plan = gate
            .plan(
                &target([25.0, 25.0, 25.0, 25.0, 25.0], Some(25.0)),
                Some(&[0; 6]),
            )
            .unwrap();
        assert!(plan.segments().len() >= 4, "{plan:?}");
        assert!(plan.segment_ms().iter().all(|&ms| ms <= 2500));
        assert_eq!(plan.total_ms(), plan.segment_ms().iter().sum::<u64>());
    }

    #[test]
    fn refusals_name_the_joint_and_limit() {
        let gate = Gate::from_config(&config());
        let pose = [0; 6];
        let r = gate
            .plan(&target([95.0, 0.0, 0.0, 0.0, 0.0], None), Some(&pose))
            .unwrap_err();
        assert_eq!(
            r,
            Refusal::OutsideSoftLimits {
                joint: Joint::Base,
                value_deg: 95.0,
                min_deg: -80.0,
                max_deg: 90.0
            }
        );
        assert!(
            r.to_string().contains("base") && r.to_string().contains("-80..90"),
            "{r}"
        );
        let r = gate
            .plan(&target([0.0, f64::NAN, 0.0, 0.0, 0.0], None), Some(&pose))
            .unwrap_err();
        assert!(matches!(
            r,
            Refusal::NotFinite {
                joint: Joint::Shoulder,
                ..
            }
        ));
        let r = gate
            .plan(&target([0.0; 5], Some(f64::INFINITY)), Some(&pose))
            .unwrap_err();
        assert!(matches!(
            r,
            Refusal::NotFinite {
                joint: Joint::Gripper,
                ..
            }
        ));
        let r = gate
            .plan(&target([0.0; 5], Some(40.0)), Some(&pose))
            .unwrap_err();
        assert!(matches!(
            r,
            Refusal::OutsideSoftLimits {
                joint: Joint::Gripper,
                ..
            }
        ));
        assert_eq!(
            gate.plan(&target([0.0; 5], Some(0.0)), None).unwrap_err(),
            Refusal::PoseUnknown
        );
        assert!(
            gate.check_target(&target([0.0, 81.0, 0.0, 0.0, 0.0], None))
                .is_err()
        );
        assert!(
            gate.check_target(&target([0.0, 80.0, 0.0, 0.0, 0.0], None))
                .is_ok()
        );
    }

    #[test]
    fn offsets_can_push_beyond_the_firmware_range() {
        let mut c = config();
        c.joints.elbow.offset_deg = 5.0;
        let gate = Gate::from_config(&c);
        let r = gate
            .plan(&target([0.0, 0.0, 88.0, 0.0, 0.0], None), Some(&[0; 6]))
            .unwrap_err();
        assert!(
            matches!(
                r,
                Refusal::BeyondFirmwareRange {
                    joint: Joint::Elbow,
                    ..
                }
            ),
            "{r}"
        );
        let plan = gate
            .plan(&target([0.0, 0.0, -10.0, 0.0, 0.0], None), Some(&[0; 6]))
            .unwrap();
        assert_eq!(plan.target()[2], -5);
    }

    #[test]
    fn rounding_never_steps_past_a_limit() {
        let mut c = config();
        c.joints.shoulder.offset_deg = 0.6;
        let gate = Gate::from_config(&c);
        // 80 + 0.6 = 80.6 would round to 81, i.e. joint 80.4: the gate commands 80 instead.
        let plan = gate
            .plan(
                &target([0.0, 80.0, 0.0, 0.0, 0.0], None),
                Some(&[0, 70, 0, 0, 0, 0]),
            )
            .unwrap();
        assert_eq!(plan.target()[1], 80);
    }

    #[test]
    fn same_pose_needs_no_segment_and_gripper_is_kept() {
        let gate = Gate::from_config(&config());
        let pose = [0, 0, 0, 0, -10, 35];
        let plan = gate
            .plan(&target([0.0, 0.0, 0.0, 0.0, -10.0], None), Some(&pose))
            .unwrap();
        assert!(plan.is_empty());
        assert_eq!(plan.target(), pose);
        assert_eq!(plan.worst_stop_latency_ms(), 0);
    }

    #[test]
    fn a_segment_limit_below_the_shortest_set_is_refused_not_exceeded() {
        let mut c = config();
        c.safety.max_segment_ms = 300; // validation refuses this; the gate must not rely on it
        let gate = Gate::from_config(&c);
        let r = gate
            .plan(&target([5.0, 5.0, 5.0, 5.0, 5.0], Some(5.0)), Some(&[0; 6]))
            .unwrap_err();
        assert!(
            matches!(
                r,
                Refusal::SegmentTooLong {
                    max_segment_ms: 300,
                    ..
                }
            ),
            "{r}"
        );
    }

    #[test]
    fn start_far_outside_limits_is_refused() {
        let mut c = config();
        c.joints.gripper.min_deg = 30.0;
        c.gripper.open_deg = 30.0;
        c.gripper.closed_deg = 35.0;
        c.gripper.hold_deg = 35.0;
        let gate = Gate::from_config(&c);
        let r = gate
            .plan(&target([0.0; 5], Some(30.0)), Some(&[0; 6]))
            .unwrap_err();
        assert!(
            matches!(
                r,
                Refusal::StartOutsideLimits {
                    joint: Joint::Gripper,
                    ..
                }
            ),
            "{r}"
        );
    }

    fn angle() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => -200.0f64..200.0,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
            2 => (-90i32..=90).prop_map(f64::from),
        ]
    }

    fn rig() -> impl Strategy<Value = Config> {
        (
            proptest::array::uniform6(-10.0f64..10.0),
            proptest::array::uniform6(prop_oneof![Just(1i8), Just(-1i8)]),
            1.0f64..60.0,
            100u64..4000,
        )
            .prop_map(|(offsets, dirs, step, seg)| {
                let mut c = config();
                for (i, joint) in Joint::ALL.into_iter().enumerate() {
                    let j = c.joints.get_mut(joint);
                    j.offset_deg = offsets[i];
                    j.direction = dirs[i];
                }
                c.safety.max_step_deg = step;
                c.safety.max_segment_ms = seg;
                c
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// Nothing outside the limits can ever be encoded, whatever is asked and wherever the arm
        /// is; every segment is within max step and max segment time; NaN/inf never pass.
        #[test]
        fn nothing_outside_the_limits_is_ever_encoded(
            c in rig(),
            q in proptest::array::uniform5(angle()),
            g in proptest::option::of(angle()),
            pose in proptest::array::uniform6(-90i32..=90),
        ) {
            let gate = Gate::from_config(&c);
            let t = target(q, g);
            match gate.plan(&t, Some(&pose)) {
                Err(_) => {}
                Ok(plan) => {
                    prop_assert!(q.iter().all(|v| v.is_finite()));
                    prop_assert!(g.is_none_or(f64::is_finite));
                    let mut prev = pose;
                    for (seg, ms) in plan.segments().iter().zip(plan.segment_ms()) {
                        let a = seg.servo_deg();
                        for joint in Joint::ALL {
                            let ch = gate.map().channel(joint).index();
                            let j = c.joints.get(joint);
                            let back = gate.map().joint_from_servo(joint, f64::from(a[ch]));
                            prop_assert!(back >= j.min_deg - 1e-9 && back <= j.max_deg + 1e-9,
                                "{joint} servo {} = joint {back} outside {}..{}", a[ch], j.min_deg, j.max_deg);
                            prop_assert!(a[ch].abs() <= 90);
                            prop_assert!(f64::from(a[ch].abs_diff(prev[ch])) <= c.safety.max_step_deg);
                        }
                        prop_assert!(*ms <= c.safety.max_segment_ms);
                        let bytes = encode_set(seg);
                        prop_assert!(bytes.len() <= c.serial.rx_buffer_bytes);
                        prev = a;
                    }
                    // The plan lands where asked, to the nearest allowed whole degree.
                    for joint in Joint::ARM {
                        let ch = gate.map().channel(joint).index();
                        let want = gate.map().servo_from_joint(joint, q[joint.index()]);
                        prop_assert!((f64::from(plan.target()[ch]) - want).abs() <= 1.0 + 1e-9);
                    }
                }
            }
        }

        #[test]
        fn non_finite_is_always_refused(
            i in 0usize..5,
            bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
        ) {
            let gate = Gate::from_config(&config());
            let mut q = [0.0; 5];
            q[i] = bad;
            let refused = matches!(gate.plan(&target(q, None), Some(&[0; 6])), Err(Refusal::NotFinite { .. }));
            prop_assert!(refused);
        }
    }
}
