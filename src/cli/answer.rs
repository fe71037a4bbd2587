//! A `--json` command answers on stdout on failure too: a command that has its own failure
//! answer (`arm`, `sort`: what was sent, whether the pose is known, the report so far) writes
//! it; for any other failure the answer is `{"error":{"kind":..,"message":..},"exit_code":n}`.

use super::write_out;
use crate::exit::{CommandError, ExitCode};
use std::io::{self, Write};

/// Counts what went through, so that a failure answer is written only where none was.
pub(super) struct Tracked<'a> {
    inner: &'a mut dyn Write,
    written: usize,
}

impl<'a> Tracked<'a> {
    pub(super) fn new(inner: &'a mut dyn Write) -> Self {
        Tracked { inner, written: 0 }
    }
}

impl Write for Tracked<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.written += n;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// The stable name of an exit code, for scripts.
pub(crate) fn kind(code: ExitCode) -> &'static str {
    match code {
        ExitCode::Ok => "ok",
        ExitCode::BadInput => "bad_input",
        ExitCode::Unreachable => "unreachable",
        ExitCode::Refused => "refused",
        ExitCode::Fault => "fault",
        ExitCode::NotFound => "not_found",
    }
}

/// `{"kind":..,"message":..}`: the `error` member of every failure answer.
pub(crate) fn error_value(kind: &str, message: &str) -> serde_json::Value {
    serde_json::json!({ "kind": kind, "message": message })
}

/// After a `--json` command: when it failed and wrote nothing, the generic failure answer.
pub(super) fn on_failure(
    result: &Result<ExitCode, CommandError>,
    out: &mut Tracked<'_>,
) -> Result<(), CommandError> {
    let Err(e) = result else {
        return Ok(());
    };
    if out.written > 0 {
        return Ok(());
    }
    let answer = serde_json::json!({
        "error": error_value(kind(e.code), &e.message),
        "exit_code": e.code as u8,
    });
    write_out(out, &format!("{answer}\n"))
}

/// The answer to a command line that did not parse (`visarm fk --joints 1,2 --json`): the
/// parser's first line, as a bad input. Clap itself exits with 2, the same code.
pub fn usage_answer(message: &str) -> String {
    let first = message.lines().next().unwrap_or_default();
    let first = first.strip_prefix("error: ").unwrap_or(first);
    let code = ExitCode::BadInput;
    let answer = serde_json::json!({
        "error": error_value(kind(code), first),
        "exit_code": code as u8,
    });
    format!("{answer}\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer(result: Result<ExitCode, CommandError>, already: &str) -> String {
        let mut buf = Vec::new();
        let mut out = Tracked::new(&mut buf);
        out.write_all(already.as_bytes()).unwrap();
        on_failure(&result, &mut out).unwrap();
        String::from_utf8(buf).unwrap()
    }

    #[test]
    fn a_failure_that_wrote_nothing_gets_the_generic_answer() {
        let text = answer(Err(CommandError::new(ExitCode::Fault, "it broke")), "");
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["error"]["kind"], "fault");
        assert_eq!(v["error"]["message"], "it broke");
        assert_eq!(v["exit_code"], 5);
    }

    #[test]
    fn a_command_that_answered_itself_or_succeeded_is_left_alone() {
        let own = "{\"completed\":false}\n";
        assert_eq!(
            answer(Err(CommandError::new(ExitCode::Refused, "no")), own),
            own
        );
        assert_eq!(answer(Ok(ExitCode::Ok), ""), "");
    }
}
