//! The calibration's eyes: one frame's board registration as a [`Look`] asks for it (the
//! survey's whole-board finder with the tracked fallback, or the tracked registration from a
//! prior). The one part of the calibration with I/O (OpenCV); the CLI runs it in its loop,
//! the console on its sort thread, never on the UI thread.

use super::model::{ArmModelFixed, ArmParams, JawPoint};
use super::session::{Look, Reply};
use super::setup::{nominal, nominal_params};
use crate::camera::Frame;
use crate::config::Config;
use crate::joint::{ArmJointsDeg, Joint};
use crate::servo::ServoMap;
use crate::vision::jaw_outline::{Grey, JawSearch, finger_edges};
use crate::vision::{VisionError, VisionPipeline};
use crate::workspace::{BoardGeometry, Lens};
use nalgebra::{Isometry3, Point3};
use opencv::core::Mat;
use opencv::imgproc::{COLOR_BGR2GRAY, cvt_color_def};
use opencv::prelude::*;

pub struct Looker {
    pipeline: VisionPipeline,
    jaws: Option<JawEyes>,
}

/// What the jaws' outlines are measured with: the config's model (where the fingers should
/// be), the lens, the board's squares (the fingers are not measured in front of them).
struct JawEyes {
    model: ArmModelFixed,
    params: ArmParams,
    map: ServoMap,
    lens: Lens,
    squares: [Point3<f64>; 4],
    search: JawSearch,
}

impl Looker {
    pub fn new(config: &Config) -> Result<Looker, VisionError> {
        let j = &config.calibration.jaws;
        let jaws = j.enabled.then(|| JawEyes {
            model: nominal(config),
            params: nominal_params(config),
            map: ServoMap::from_config(config),
            lens: Lens::from_config(&config.camera),
            squares: BoardGeometry::from_config(&config.board).outline(0.0),
            search: JawSearch {
                max_grey: j.max_grey,
                search_px: j.search_px,
                border_px: j.border_px,
                point_step: j.point_step as usize,
                min_area_px: j.min_area_px as usize,
            },
        });
        Ok(Looker {
            pipeline: VisionPipeline::new(config)?,
            jaws,
        })
    }

    /// Registers the board in `frame` as `look` says, and measures the jaws' outlines there
    /// when `[calibration.jaws]` asks.
    pub fn look(&mut self, look: &Look, frame: &Frame) -> Result<Reply, VisionError> {
        let reply = self.register(look, frame)?;
        let (Some(eyes), Reply::Registered { pose, .. }) = (&self.jaws, &reply) else {
            return Ok(reply);
        };
        let joints = match look {
            Look::Survey { joints_deg } | Look::View { joints_deg, .. } => *joints_deg,
        };
        let found = eyes.measure(&gray(frame)?, &joints, pose)?;
        Ok(match reply {
            Reply::Registered {
                pose,
                corners,
                rms_px,
                ..
            } => Reply::Registered {
                pose,
                corners,
                rms_px,
                jaws: found,
            },
            other => other,
        })
    }

    fn register(&mut self, look: &Look, frame: &Frame) -> Result<Reply, VisionError> {
        match look {
            Look::Survey { joints_deg } => {
                // The whole-board finder first; a board partly out of view (a large base
                // offset turns the view) is found by the tracked registration from FK with
                // its base sweep.
                match crate::vision::survey::register_survey(&mut self.pipeline, frame, joints_deg)?
                {
                    Ok(fix) => Ok(Reply::Registered {
                        pose: fix.pose(),
                        corners: fix.fix.corners_used,
                        rms_px: fix.fix.rms_px,
                        jaws: Vec::new(),
                    }),
                    Err(miss) => {
                        let gray = gray(frame)?;
                        Ok(match self.pipeline.register(&gray, joints_deg)?.fix {
                            Some(fix) => Reply::Registered {
                                pose: fix.pose,
                                corners: fix.corners_used,
                                rms_px: fix.rms_px,
                                jaws: Vec::new(),
                            },
                            None => Reply::NotRegistered(miss.reason),
                        })
                    }
                }
            }
            Look::View { joints_deg, prior } => {
                self.pipeline.set_last_good(Some(*prior));
                let gray = gray(frame)?;
                let registered = self.pipeline.register(&gray, joints_deg)?;
                Ok(match registered.fix {
                    Some(fix) => Reply::Registered {
                        pose: fix.pose,
                        corners: fix.corners_used,
                        rms_px: fix.rms_px,
                        jaws: Vec::new(),
                    },
                    None => Reply::NotRegistered(registered.note.unwrap_or_default()),
                })
            }
        }
    }
}

impl JawEyes {
    /// The fingers' outline points in `gray` (undistorted pixels, as the fit's pinhole
    /// model has them), the arm sent to `joints`, the board registered at `board`; empty
    /// when they are not found cleanly or the board's squares may be behind them.
    fn measure(
        &self,
        gray: &Mat,
        joints: &ArmJointsDeg,
        board: &Isometry3<f64>,
    ) -> Result<Vec<JawPoint>, VisionError> {
        let mut servo = [0.0; 5];
        for ((slot, j), q) in servo.iter_mut().zip(Joint::ARM).zip(joints) {
            *slot = self.map.servo_from_joint(j, *q);
        }
        let Some(pinhole) = self.model.finger_outlines(&self.params, &servo, &[0.0; 5]) else {
            return Ok(Vec::new());
        };
        let [fx, fy, cx, cy] = self.model.pinhole;
        let distorted = |o: &Vec<[f64; 2]>| -> Vec<[f64; 2]> {
            o.iter()
                .map(|p| {
                    let (x, y) = self.lens.distort((p[0] - cx) / fx, (p[1] - cy) / fy);
                    [fx * x + cx, fy * y + cy]
                })
                .collect()
        };
        let predicted = [&pinhole[0], &pinhole[1]].map(distorted);
        let squares: Vec<[f64; 2]> = self
            .squares
            .iter()
            .filter_map(|c| self.lens.project(&(board * c)))
            .collect();
        let grey = Grey {
            width: usize::try_from(gray.cols()).unwrap_or(0),
            height: usize::try_from(gray.rows()).unwrap_or(0),
            bytes: gray.data_bytes()?,
        };
        let squares = crate::vision::jaw_view::convex_hull(squares);
        let Some(points) = finger_edges(&grey, &predicted, &squares, &self.search) else {
            return Ok(Vec::new());
        };

        Ok(points
            .into_iter()
            .map(|(finger, [u, v])| {
                let (x, y) = self.lens.undistort_pixel(u, v);
                JawPoint {
                    finger,
                    px: [fx * x + cx, fy * y + cy],
                }
            })
            .collect())
    }
}

fn gray(frame: &Frame) -> Result<Mat, VisionError> {
    let bgr = crate::vision::pipeline::frame_mat(frame)?;
    let mut gray = Mat::default();
    cvt_color_def(&bgr, &mut gray, COLOR_BGR2GRAY)?;
    Ok(gray)
}
