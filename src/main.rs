use clap::Parser;
use visarm::cli::{Cli, run};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let mut stdout = std::io::stdout().lock();
    let code = match run(cli, &mut stdout) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("visarm: {e}");
            e.code
        }
    };
    std::process::ExitCode::from(code as u8)
}
