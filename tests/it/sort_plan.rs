//! Placing into a bin the servos cannot quite reach: the green bin sits at the base's 90 deg
//! end, so a base offset pushes its point beyond the firmware's range; the planner then drops
//! within `pick.bin_drop_radius_mm`, nearest first, through the gate.

use crate::support::config;
use visarm::config::Config;
use visarm::servo::{Gate, Target};
use visarm::sort::plan::{PlanError, Planner};

/// A lift pose above the middle of the board (any reachable pose will do as the start).
const FROM_DEG: [f64; 5] = [0.0, 20.0, 60.0, 60.0, 0.0];

fn with_base_offset(offset_deg: f64, drop_radius_mm: f64) -> Config {
    let mut c = config();
    c.joints.base.offset_deg = offset_deg;
    c.pick.bin_drop_radius_mm = drop_radius_mm;
    c
}

fn xy_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn without_an_offset_the_cube_drops_on_the_bin_point() {
    let c = with_base_offset(0.0, 40.0);
    let bin = c.bins["green"];
    let place = Planner::from_config(&c).place("green", &FROM_DEG).unwrap();
    assert!(xy_distance(place.into.tool_mm, bin) < 0.5, "{place:?}");
}

#[test]
fn a_base_offset_moves_the_drop_to_the_nearest_point_the_servos_reach() {
    let c = with_base_offset(6.0, 40.0);
    let bin = c.bins["green"];
    let place = Planner::from_config(&c).place("green", &FROM_DEG).unwrap();
    let moved = xy_distance(place.into.tool_mm, bin);
    // The base can turn 6 deg less: at 260 mm that is about 27 mm, and the search is nearest
    // first in 5 mm rings.
    assert!(
        moved > 5.0 && moved <= 35.0,
        "dropped {moved:.1} mm off: {place:?}"
    );
    let gate = Gate::from_config(&c);
    for w in [&place.above, &place.into] {
        let target = Target {
            joints_deg: w.joints_deg,
            gripper_deg: None,
        };
        assert!(gate.check_target(&target).is_ok(), "{w:?}");
    }
}

#[test]
fn without_a_drop_radius_the_unreachable_bin_is_an_error() {
    let c = with_base_offset(6.0, 0.0);
    let err = Planner::from_config(&c)
        .place("green", &FROM_DEG)
        .unwrap_err();
    assert!(matches!(err, PlanError::Unreachable { .. }), "{err}");
}
