//! `visarm replay DIR --headless [--json]`: plays a recorded session's frames through today's
//! vision pipeline and counts the frames whose detections it reproduces; then tells the whole
//! session again (today's engine and driver against the recorded frames and serial replies)
//! and counts the actions and serial lines it reproduces, up to the first divergence.

use super::write_out;
use crate::exit::{CommandError, ExitCode};
use crate::record::Recording;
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
    /// Print {"frames","frames_matching","actions","actions_matching","lines","lines_matching","first_divergence"}.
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
                .map(|r| r.detections)
                .map_err(|e| e.to_string())
        })
        .map_err(|e| CommandError::bad_input(e.to_string()))?;
    let retold =
        crate::record::retell::retell(&recording, &recording.events, recording.transcript.clone())
            .map_err(|e| CommandError::bad_input(e.to_string()))?;
    let text = if args.json {
        format!(
            "{}\n",
            serde_json::json!({
                "frames": summary.frames,
                "frames_matching": summary.frames_matching,
                "actions": retold.actions,
                "actions_matching": retold.actions_matching,
                "lines": retold.lines,
                "lines_matching": retold.lines_matching,
                "first_divergence": retold.first_divergence,
            })
        )
    } else {
        let mut t = format!(
            "{} of {} frames reproduce their recorded detections\n\
             {} of {} actions and {} of {} serial lines are told again alike\n",
            summary.frames_matching,
            summary.frames,
            retold.actions_matching,
            retold.actions,
            retold.lines_matching,
            retold.lines
        );
        if let Some(d) = &retold.first_divergence {
            t.push_str(&format!(
                "first divergence: {} line {}: recorded {}, today {}\n",
                d.file,
                d.line,
                d.recorded.as_deref().unwrap_or("nothing more"),
                d.today
            ));
        }
        t
    };
    write_out(out, &text)?;
    Ok(ExitCode::Ok)
}
