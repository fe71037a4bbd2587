//! Our sub-pixel corner refinement against OpenCV's `cornerSubPix` on simulated survey frames:
//! the same corners bit for bit, from starts near the board's corners, across the whole image
//! (flat paper, cube edges, the image's rim) and with both registration windows.

use crate::support::*;
use opencv::core::{Point2f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use visarm::vision::VisionPipeline;
use visarm::vision::subpix::{GrayBytes, SubpixStop, SubpixWindow};

fn opencv_refine(
    gray: &opencv::core::Mat,
    start: [f32; 2],
    half: i32,
    stop: SubpixStop,
) -> [f32; 2] {
    let mut one = Vector::<Point2f>::new();
    one.push(Point2f::new(start[0], start[1]));
    let criteria = TermCriteria::new(
        opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
        stop.max_iterations as i32,
        stop.epsilon_px,
    )
    .unwrap();
    opencv::imgproc::corner_sub_pix(
        gray,
        &mut one,
        Size::new(half, half),
        Size::new(-1, -1),
        criteria,
    )
    .unwrap();
    let p = one.get(0).unwrap();
    [p.x, p.y]
}

#[test]
fn our_corner_refinement_is_opencvs_bit_for_bit() {
    let config = config();
    let (_, _, _, frame) = survey_frame(&config, 6, 2);
    let gray = gray(&frame);
    let bytes = GrayBytes {
        bytes: gray.data_bytes().unwrap(),
        width: gray.cols() as usize,
        height: gray.rows() as usize,
    };
    let mut pipeline = VisionPipeline::new(&config).unwrap();
    let q = config.poses.survey_deg;
    let board = pipeline.process(&frame, &q).unwrap();
    assert!(board.workspace_found, "{board:?}");
    let predicted = pipeline.registrar().predict(&pipeline.last_good().unwrap());
    let mut starts: Vec<[f32; 2]> = Vec::new();
    for p in &predicted {
        for du in [-3.3, 0.0, 2.7] {
            for dv in [-2.1, 0.0, 3.6] {
                starts.push([(p[0] + du) as f32, (p[1] + dv) as f32]);
            }
        }
    }
    let near_corners = starts.len();
    for v in (0..gray.rows()).step_by(23) {
        for u in (0..gray.cols()).step_by(37) {
            starts.push([u as f32 + 0.37, v as f32 + 0.61]);
        }
    }
    let r = &config.vision.registration;
    let stops = [
        SubpixStop {
            max_iterations: 40,
            epsilon_px: 1e-3,
        },
        SubpixStop {
            max_iterations: 3,
            epsilon_px: 0.1,
        },
    ];
    for half in [r.fine_window_px, r.coarse_window_px] {
        let mut ours = SubpixWindow::new(half as usize);
        for stop in stops {
            let (mut compared, mut moved) = (0, 0);
            for (n, &start) in starts.iter().enumerate() {
                let theirs = opencv_refine(&gray, start, half as i32, stop);
                let Some(mine) = ours.refine(&bytes, start, stop) else {
                    continue;
                };
                assert_eq!(
                    (mine[0].to_bits(), mine[1].to_bits()),
                    (theirs[0].to_bits(), theirs[1].to_bits()),
                    "window {half}, {stop:?}, start {start:?}: ours {mine:?}, OpenCV's {theirs:?}"
                );
                compared += 1;
                moved += usize::from(n < near_corners && mine != start);
            }
            // Ours answers for nearly every start (only a patch at the image's rim is OpenCV's),
            // and the starts near the corners really move (but near those the cubes cover).
            assert!(
                compared * 10 >= starts.len() * 9,
                "{compared} of {}",
                starts.len()
            );
            assert!(moved * 3 >= near_corners * 2, "{moved} of {near_corners}");
        }
    }
}

#[test]
fn a_patch_reaching_the_image_rim_is_left_to_opencv() {
    let bytes = vec![128u8; 64 * 48];
    let image = GrayBytes {
        bytes: &bytes,
        width: 64,
        height: 48,
    };
    let mut w = SubpixWindow::new(4);
    let stop = SubpixStop {
        max_iterations: 40,
        epsilon_px: 1e-3,
    };
    // The 11 x 11 patch around (5.5, 20) starts at column 0: inside. One column further left
    // it would need column -1.
    assert!(w.refine(&image, [5.5, 20.0], stop).is_some());
    assert!(w.refine(&image, [4.9, 20.0], stop).is_none());
    // The patch's bilinear samples read one past its last column: that must be in the image.
    assert!(w.refine(&image, [57.4, 20.0], stop).is_some());
    assert!(w.refine(&image, [58.0, 20.0], stop).is_none());
    // A flat image has no gradient: the start stands.
    assert_eq!(w.refine(&image, [30.25, 20.5], stop), Some([30.25, 20.5]));
}
