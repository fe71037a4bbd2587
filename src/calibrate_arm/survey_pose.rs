//! A survey pose the calibrated arm can reach. The shipped survey pose holds the wrist pitch
//! at 90°, the firmware's end: a wrist-pitch offset of +0.2° found by the calibration already
//! asks for a servo angle of 90.2°, and the sort could never reach its survey again. Writing
//! the offsets then moves the survey pose the fewest whole degrees (one or two joints) that
//! the gate accepts and from which the calibrated model still sees the whole board with its
//! paper; if none does within the largest offset a calibration may find, the write is
//! refused as before.

use super::setup::{nominal, nominal_params, view_settings};
use super::views::sees_board;
use crate::config::Config;
use crate::joint::{ArmJointsDeg, Joint};
use crate::servo::{Gate, ServoMap, Target};
use crate::workspace::BoardGeometry;

/// The survey pose moved so that `calibrated` (the config with the fit in it) reaches it.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyMove {
    pub from_deg: ArmJointsDeg,
    pub to_deg: ArmJointsDeg,
    /// Why the old one is out of reach (the gate's refusal).
    pub why: String,
}

impl SurveyMove {
    /// "wrist_pitch 90.0 -> 89.0 deg" for each joint that changed.
    pub fn describe(&self) -> String {
        Joint::ARM
            .iter()
            .zip(self.from_deg.iter().zip(&self.to_deg))
            .filter(|(_, (a, b))| a != b)
            .map(|(j, (a, b))| format!("{} {a:.1} -> {b:.1} deg", j.key()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Whether `q` passes the gate of `config` with the gripper open.
pub(super) fn reachable(gate: &Gate, config: &Config, q: &ArmJointsDeg) -> Result<(), String> {
    gate.check_target(&Target {
        joints_deg: *q,
        gripper_deg: Some(config.gripper.open_deg),
    })
    .map_err(|r| r.to_string())
}

/// The nearest survey pose `calibrated` reaches and sees the board from, when its own
/// survey pose is out of reach: one joint moved by whole degrees (the firmware's step), at
/// most `calibration.max_offset_deg`, and perhaps a second one as far to keep the board in
/// view; the fewest degrees in all. `Ok(None)`: reachable as it is. `Err(why)`: out of reach
/// and no pose near it will do.
pub fn reachable_survey(calibrated: &Config) -> Result<Option<SurveyMove>, String> {
    let gate = Gate::from_config(calibrated);
    let from = calibrated.poses.survey_deg;
    let Err(why) = reachable(&gate, calibrated, &from) else {
        return Ok(None);
    };
    let model = nominal(calibrated);
    let params = nominal_params(calibrated);
    let settings = view_settings(calibrated);
    let outline =
        BoardGeometry::from_config(&calibrated.board).outline(calibrated.vision.board_margin_mm);
    let map = ServoMap::from_config(calibrated);
    // Whole degrees: the firmware moves by no less, so a finer shift buys nothing. One joint
    // moved off its limit, and another turned back to keep the board in view (the wrist
    // pitch tilts the camera off the board; the elbow brings it back), fewest degrees first.
    let k = calibrated.calibration.max_offset_deg.ceil().max(0.0) as i32;
    let mut shifts: Vec<(usize, i32, usize, i32)> = Vec::new();
    for i in 0..from.len() {
        for di in (-k..=k).filter(|d| *d != 0) {
            shifts.push((i, di, i, 0));
            for j in (0..from.len()).filter(|j| *j != i) {
                for dj in (-k..=k).filter(|d| *d != 0) {
                    shifts.push((i, di, j, dj));
                }
            }
        }
    }
    shifts.sort_by_key(|(_, di, _, dj)| (di.abs() + dj.abs(), dj.abs()));
    for (i, di, j, dj) in shifts {
        let mut q = from;
        for (index, d) in [(i, di), (j, dj)] {
            if let Some(v) = q.get_mut(index) {
                *v += f64::from(d);
            }
        }
        if reachable(&gate, calibrated, &q).is_ok()
            && sees_board(
                &model,
                &params,
                &map.whole_servo_deg(&q),
                &outline,
                &settings,
            )
        {
            return Ok(Some(SurveyMove {
                from_deg: from,
                to_deg: q,
                why,
            }));
        }
    }
    Err(why)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_pitch_offset(deg: f64) -> Config {
        let mut c = crate::config::shipped();
        c.joints.get_mut(Joint::WristPitch).offset_deg = deg;
        c
    }

    #[test]
    fn a_reachable_survey_pose_is_kept() {
        assert_eq!(reachable_survey(&crate::config::shipped()), Ok(None));
    }

    #[test]
    fn a_wrist_pitch_past_the_firmware_end_moves_the_pose_the_least_whole_degrees() {
        for (offset, to) in [(0.2, 89.0), (1.7, 88.0), (4.0, 86.0)] {
            let c = with_pitch_offset(offset);
            let moved = reachable_survey(&c).expect("a pose near it sees the board");
            let moved = moved.expect("the shipped survey pose is out of reach");
            let mut want = c.poses.survey_deg;
            want[3] = to;
            assert_eq!(moved.to_deg, want, "offset {offset}");
            assert!(moved.why.contains("wrist_pitch"), "{}", moved.why);
            assert_eq!(moved.describe(), format!("wrist_pitch 90.0 -> {to:.1} deg"));
            let gate = Gate::from_config(&c);
            assert!(reachable(&gate, &c, &moved.to_deg).is_ok());
        }
    }

    #[test]
    fn a_large_wrist_pitch_offset_turns_a_second_joint_to_keep_the_board_in_view() {
        let c = with_pitch_offset(7.0);
        let moved = reachable_survey(&c)
            .expect("a pose near it sees the board")
            .expect("out of reach as it is");
        let from = c.poses.survey_deg;
        let changed: Vec<usize> = (0..5).filter(|i| moved.to_deg[*i] != from[*i]).collect();
        assert!(changed.contains(&3), "{moved:?}");
        assert!(moved.to_deg[3] <= 83.0, "{moved:?}");
        assert_eq!(changed.len(), 2, "{moved:?}");
        let gate = Gate::from_config(&c);
        assert!(reachable(&gate, &c, &moved.to_deg).is_ok());
        // The pitch alone moved that far loses the board: the second joint is needed.
        let mut alone = from;
        alone[3] = moved.to_deg[3];
        let settings = view_settings(&c);
        let outline = BoardGeometry::from_config(&c.board).outline(c.vision.board_margin_mm);
        let map = ServoMap::from_config(&c);
        let servo = |q: &ArmJointsDeg| map.whole_servo_deg(q);
        let model = nominal(&c);
        let params = nominal_params(&c);
        assert!(sees_board(
            &model,
            &params,
            &servo(&moved.to_deg),
            &outline,
            &settings
        ));
        if changed.len() == 2 {
            assert!(!sees_board(
                &model,
                &params,
                &servo(&alone),
                &outline,
                &settings
            ));
        }
    }

    #[test]
    fn no_pose_near_it_that_loses_the_board_is_offered() {
        // With the board far out of view from every shifted pose, the move is refused.
        let mut c = with_pitch_offset(2.0);
        c.camera.mount.rotation_rpy_deg[0] += 90.0;
        let r = reachable_survey(&c);
        assert!(
            matches!(&r, Err(why) if why.contains("wrist_pitch")),
            "{r:?}"
        );
    }
}
