//! Runs a decoder with the process's stderr pointed at `/dev/null`: libpng and libjpeg print
//! their own complaints ("libpng error: Not enough image data") straight to file descriptor 2,
//! which would put a second, raw line under a refusal and scribble over the console's screen.
//! The error itself still comes back through OpenCV and is reported in one line.
//!
//! The redirection is process-wide, so decodes take a lock: two of them interleaving could
//! otherwise restore the descriptors in the wrong order and leave stderr silenced.

use std::os::fd::AsRawFd;
use std::sync::{Mutex, PoisonError};

static STDERR: Mutex<()> = Mutex::new(());

const STDERR_FD: i32 = 2;

/// `f()` with stderr silenced; when it cannot be silenced, `f()` all the same.
pub fn quietly<T>(f: impl FnOnce() -> T) -> T {
    let _lock = STDERR.lock().unwrap_or_else(PoisonError::into_inner);
    let Ok(null) = std::fs::OpenOptions::new().write(true).open("/dev/null") else {
        return f();
    };
    let Ok(saved) = nix::unistd::dup(STDERR_FD) else {
        return f();
    };
    if nix::unistd::dup2(null.as_raw_fd(), STDERR_FD).is_err() {
        let _ = nix::unistd::close(saved);
        return f();
    }
    let out = f();
    let _ = nix::unistd::dup2(saved, STDERR_FD);
    let _ = nix::unistd::close(saved);
    out
}
