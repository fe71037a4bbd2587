//! The calibration's eyes: one frame's board registration as a [`Look`] asks for it (the
//! survey's whole-board finder with the tracked fallback, or the tracked registration from a
//! prior). The one part of the calibration with I/O (OpenCV); the CLI runs it in its loop,
//! the console on its sort thread, never on the UI thread.

use super::session::{Look, Reply};
use crate::camera::Frame;
use crate::config::Config;
use crate::vision::{VisionError, VisionPipeline};
use opencv::core::Mat;
use opencv::imgproc::{COLOR_BGR2GRAY, cvt_color_def};

pub struct Looker {
    pipeline: VisionPipeline,
}

impl Looker {
    pub fn new(config: &Config) -> Result<Looker, VisionError> {
        Ok(Looker {
            pipeline: VisionPipeline::new(config)?,
        })
    }

    /// Registers the board in `frame` as `look` says.
    pub fn look(&mut self, look: &Look, frame: &Frame) -> Result<Reply, VisionError> {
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
                    }),
                    Err(miss) => {
                        let gray = gray(frame)?;
                        Ok(match self.pipeline.register(&gray, joints_deg)?.fix {
                            Some(fix) => Reply::Registered {
                                pose: fix.pose,
                                corners: fix.corners_used,
                                rms_px: fix.rms_px,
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
                    },
                    None => Reply::NotRegistered(registered.note.unwrap_or_default()),
                })
            }
        }
    }
}

fn gray(frame: &Frame) -> Result<Mat, VisionError> {
    let bgr = crate::vision::pipeline::frame_mat(frame)?;
    let mut gray = Mat::default();
    cvt_color_def(&bgr, &mut gray, COLOR_BGR2GRAY)?;
    Ok(gray)
}
