//! `visarm detect --image FILE`: the vision pipeline on one photo of the survey view.

use super::values::within_soft_limits;
use super::write_out;
use crate::camera::{ImageError, SizeRule, read_image};
use crate::config::{Config, PositionMethod};
use crate::exit::{CommandError, ExitCode};
use crate::joint::JointList;
use crate::vision::VisionPipeline;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct DetectArgs {
    /// The image to analyse (the camera's size and calibration unless --whole-image).
    #[arg(long, value_name = "FILE")]
    pub image: PathBuf,
    /// Skip the board: pixel-only detections anywhere in the image (area limits from the config).
    #[arg(long)]
    pub whole_image: bool,
    /// Joint angles the arm was commanded to when the photo was taken (default: survey pose),
    /// q1,..,q5 deg: they predict where the board is.
    #[arg(long, allow_hyphen_values = true, value_name = "DEG,..")]
    pub joints: Option<JointList>,
    /// How each cube's position is measured, overriding `[vision] position_method`: its top
    /// face (parallax-correct) or the paper's equation 16 on the whole blob (for comparison).
    #[arg(long, value_enum, value_name = "METHOD")]
    pub position: Option<PositionArg>,
    #[arg(long)]
    pub json: bool,
}

/// `--position`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PositionArg {
    /// `top_face`.
    TopFace,
    /// `eq16`.
    Eq16,
}

impl From<PositionArg> for PositionMethod {
    fn from(a: PositionArg) -> Self {
        match a {
            PositionArg::TopFace => PositionMethod::TopFace,
            PositionArg::Eq16 => PositionMethod::Eq16,
        }
    }
}

pub fn run(
    config: &Config,
    args: &DetectArgs,
    out: &mut dyn Write,
) -> Result<ExitCode, CommandError> {
    let [.., survey_roll_deg] = config.poses.survey_deg;
    let q = args.joints.map_or(config.poses.survey_deg, |list| {
        list.resolve(survey_roll_deg)
    });
    within_soft_limits(config, "--joints", &q)?;
    // Pixel-only detection takes any size up to the largest frame; the board's needs the
    // camera's, checked on the header before the image is decoded.
    let rule = if args.whole_image {
        SizeRule::at_most_max()
    } else {
        SizeRule::camera(&config.camera)
    };
    let frame = read_image(&args.image, rule).map_err(|e| {
        let hint = match e {
            ImageError::Size { .. } if !args.whole_image => {
                " (use --whole-image for pixel-only detection)"
            }
            _ => "",
        };
        CommandError::bad_input(format!("{e}{hint}")).with_source(e)
    })?;
    let fault = |e: crate::vision::VisionError| CommandError::new(ExitCode::Fault, e.to_string());
    let mut config = config.clone();
    if let Some(p) = args.position {
        config.vision.position_method = p.into();
    }
    let config = &config;
    let mut pipeline = VisionPipeline::new(config).map_err(fault)?;
    let report = if args.whole_image {
        pipeline.process_whole_image(&frame).map_err(fault)?
    } else {
        pipeline.process(&frame, &q).map_err(fault)?
    };
    let mut prior = Prior {
        joints_deg: q,
        from: if args.joints.is_some() {
            "--joints"
        } else {
            "the survey pose (no --joints)"
        },
        board_offset_px: pipeline.last_good().and_then(|seen| {
            (!args.whole_image).then(|| prior_offset_px(&pipeline, &pipeline.fk_pose(&q), &seen))
        }),
        warning: None,
    };
    let far = prior
        .board_offset_px
        .filter(|d| *d > config.vision.registration.search_radius_px);
    prior.warning = far.map(|d| {
        format!(
            "the board sits {d:.0} px from where {} predicts it \
             (more than vision.registration.search_radius_px): was the frame taken there? \
             Pass the frame's joints with --joints",
            prior.from
        )
    });
    let text = if args.json {
        let json = serde_json::to_string(&DetectReport {
            report: &report,
            prior: &prior,
        })
        .map_err(|e| {
            CommandError::new(ExitCode::Fault, format!("cannot encode the report: {e}"))
        })?;
        format!("{json}\n")
    } else {
        let mut t = match (report.workspace_found, report.reprojection_rms_px) {
            (true, Some(rms)) => format!(
                "board: {} ({} corners, reprojection RMS {rms:.2} px)\n",
                report.pose_source, report.corners_used
            ),
            (true, None) => format!("board: {}\n", report.pose_source),
            (false, _) if args.whole_image => "board: skipped (--whole-image)\n".to_string(),
            (false, _) => "board: not found\n".to_string(),
        };
        if let Some(note) = &report.registration_note {
            t.push_str(&format!("  {note}\n"));
        }
        if let Some(check) = &report.pose_check {
            t.push_str(&format!("  {check}\n"));
        }
        t.push_str(&format!(
            "prior: {} at ({})\n",
            prior.from,
            q.iter()
                .map(|a| format!("{a:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        if report.workspace_found && config.vision.position_method == PositionMethod::Eq16 {
            t.push_str("positions: eq16 (the paper's equation 16 on each whole blob's centroid)\n");
        }
        t.push_str(&format!("{} cubes\n", report.detections.len()));
        for d in &report.detections {
            let at = match d.robot_mm {
                Some([x, y, z]) => format!("robot ({x:.1}, {y:.1}, {z:.1}) mm"),
                None => "robot position unknown".to_string(),
            };
            t.push_str(&format!(
                "  {:<7} pixel ({:.1}, {:.1})  {at}  yaw {:.1} deg  area {:.0} px\n",
                d.color, d.pixel[0], d.pixel[1], d.yaw_deg, d.area_px
            ));
        }
        for h in &report.maybe_hidden {
            t.push_str(&format!("  maybe hidden: {h}\n"));
        }
        t
    };
    // One photo, so one line each (the per-frame pipeline traces them).
    for h in &report.maybe_hidden {
        tracing::info!("{h}");
    }
    write_out(out, &text)?;
    if let Some(w) = &prior.warning {
        // On stderr too, so a script that only shows the JSON's exit code still tells a person.
        eprintln!("visarm: warning: {w}");
    }
    // As `register` does: a board that is not there is an answer a script must not miss (the
    // report still printed: the pixels are real).
    if !args.whole_image && !report.workspace_found {
        return Ok(ExitCode::NotFound);
    }
    Ok(ExitCode::Ok)
}

/// What the board was predicted from: the joints the frame is taken to be from.
#[derive(Debug, serde::Serialize)]
struct Prior {
    joints_deg: [f64; 5],
    from: &'static str,
    /// How far the registered board sits from the prediction: the inner corners' mean
    /// distance, px.
    board_offset_px: Option<f64>,
    /// Said when the board sits farther than `search_radius_px` from the prediction.
    #[serde(skip_serializing_if = "Option::is_none")]
    warning: Option<String>,
}

#[derive(Debug, serde::Serialize)]
struct DetectReport<'a> {
    #[serde(flatten)]
    report: &'a crate::vision::FrameReport,
    prior: &'a Prior,
}

/// Mean image distance between the inner corners under the predicted and the seen pose, px.
fn prior_offset_px(
    pipeline: &VisionPipeline,
    predicted: &crate::vision::geometry::BoardPose,
    seen: &crate::vision::geometry::BoardPose,
) -> f64 {
    let r = pipeline.registrar();
    let (a, b) = (r.predict(predicted), r.predict(seen));
    let d: Vec<f64> = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .filter(|d| d.is_finite())
        .collect();
    if d.is_empty() {
        f64::INFINITY
    } else {
        d.iter().sum::<f64>() / d.len() as f64
    }
}
