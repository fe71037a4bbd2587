//! `visarm replay DIR --headless [--json]`: plays a recorded session's frames through today's
//! vision pipeline and counts the frames whose detections it reproduces.

use super::write_out;
use crate::exit::{CommandError, ExitCode};
use crate::record::Recording;
use crate::sort::eyes::recorded;
use crate::vision::VisionPipeline;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The session directory (as written by `--record`).
    pub dir: PathBuf,
    /// No terminal: replay every frame and print the summary.
    #[arg(long)]
    pub headless: bool,
    /// Print {"frames":n,"frames_matching":m}.
    #[arg(long)]
    pub json: bool,
}

/// Replays with the recording's own config (the one the session ran with).
pub fn run(args: &ReplayArgs, out: &mut dyn Write) -> Result<ExitCode, CommandError> {
    if !args.headless {
        return Err(CommandError::bad_input(
            "give --headless: replay in the console is not there yet",
        ));
    }
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    let recording =
        Recording::open(&args.dir).map_err(|e| CommandError::bad_input(e.to_string()))?;
    let mut pipeline = VisionPipeline::new(&recording.config)
        .map_err(|e| CommandError::new(ExitCode::Fault, e.to_string()))?;
    let summary = recording
        .replay(|frame, joints| {
            pipeline
                .process(frame, joints)
                .map(|r| r.detections.iter().map(recorded).collect())
                .map_err(|e| e.to_string())
        })
        .map_err(|e| CommandError::bad_input(e.to_string()))?;
    let text = if args.json {
        format!(
            "{}\n",
            serde_json::json!({ "frames": summary.frames, "frames_matching": summary.frames_matching })
        )
    } else {
        format!(
            "{} of {} frames reproduce their recorded detections\n",
            summary.frames_matching, summary.frames
        )
    };
    write_out(out, &text)?;
    Ok(ExitCode::Ok)
}
