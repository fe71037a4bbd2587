//! The `visarm` binary: parses the command line and hands it to `cli::run`; the exit code is
//! the command's, or 128 + n when the console ended on signal n.

use clap::Parser;
use visarm::cli::{Cli, run};

fn main() -> std::process::ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // A `--json` command answers on stdout whatever happens, a bad command line too
            // (help and version are no failure).
            if e.use_stderr() && std::env::args_os().any(|a| a == "--json") {
                print!("{}", visarm::cli::usage_answer(&e.to_string()));
            }
            e.exit()
        }
    };
    // Not locked for the whole run: the console's signal thread may have to restore the
    // terminal through stdout while this thread waits.
    let mut stdout = std::io::stdout();
    let code = match run(cli, &mut stdout) {
        Ok(code) => code as u8,
        Err(e) => {
            eprintln!("visarm: {e}");
            e.code as u8
        }
    };
    // The console ended on a signal: exit as a shell reports a process it ended (128 + n).
    match visarm::tui::signals::received() {
        Some(signal) => std::process::ExitCode::from(visarm::tui::signals::exit_status(signal)),
        None => std::process::ExitCode::from(code),
    }
}
