//! The fine-pass-first refinement from a last good pose: on the frame it came from it gives
//! the pose the full tracking gives, and from a pose a few pixels off it declines, so the
//! coarse passes run and nothing is lost.

use crate::support::*;
use nalgebra::{Isometry3, Vector3};
use visarm::vision::VisionPipeline;
use visarm::vision::geometry::BoardPose;
use visarm::vision::register::Registrar;

/// The largest image distance between the board features under two poses, px.
fn moved_px(r: &Registrar<'_>, a: &BoardPose, b: &BoardPose) -> f64 {
    r.predict(a)
        .iter()
        .zip(r.predict(b))
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max)
}

#[test]
fn from_its_own_pose_the_fine_pass_alone_gives_the_full_tracking_pose() {
    let config = config();
    for (seed, cubes) in [(1, 6), (2, 12)] {
        let (_, _, _, frame) = survey_frame(&config, cubes, seed);
        let g = gray(&frame);
        let pipeline = VisionPipeline::new(&config).unwrap();
        let r = pipeline.registrar();
        let fk = pipeline.fk_pose(&config.poses.survey_deg);
        let full = r.track(&g, &fk, true).unwrap().unwrap();
        let close = r
            .refine_close(&g, &full.pose)
            .unwrap()
            .expect("the frame's own pose is settled by the fine pass");
        let d = moved_px(&r, &full.pose, &close.pose);
        assert!(d < 0.1, "seed {seed}: the poses differ by {d:.3} px");
        assert!(
            close.corners_used + 2 >= full.corners_used,
            "seed {seed}: {} corners against the full tracking's {}",
            close.corners_used,
            full.corners_used
        );
        assert_eq!(close.check.as_ref().map(|c| c.shift_squares), Some([0, 0]));
    }
}

#[test]
fn a_pose_a_few_pixels_off_is_left_to_the_coarse_passes() {
    let config = config();
    let (_, _, _, frame) = survey_frame(&config, 6, 3);
    let g = gray(&frame);
    let pipeline = VisionPipeline::new(&config).unwrap();
    let r = pipeline.registrar();
    let fk = pipeline.fk_pose(&config.poses.survey_deg);
    let truth = r.track(&g, &fk, true).unwrap().unwrap().pose;
    // 3 mm and a fifth of a degree off: a few pixels, inside the fine window's reach but
    // beyond what it settles well.
    let off = truth
        * Isometry3::translation(3.0, -2.0, 0.0)
        * Isometry3::rotation(Vector3::new(0.0, 0.0, 0.2_f64.to_radians()));
    let shift = moved_px(&r, &truth, &off);
    assert!(
        shift > config.vision.registration.fine_first_max_move_px,
        "{shift}"
    );
    assert!(r.refine_close(&g, &off).unwrap().is_none());
    let tracked = r.track(&g, &off, false).unwrap().unwrap();
    let d = moved_px(&r, &truth, &tracked.pose);
    assert!(
        d < 0.1,
        "the coarse passes from the offset pose: {d:.3} px off"
    );
}
