//! Standard output that a closed pipe cannot break. `supervisor runs list | head -1` or
//! `run --json | head -1` close the pipe after the first line: Rust ignores SIGPIPE, so a
//! plain `println!` would panic on the next write (exit 101) and, mid-cycle, leave the run
//! half-recorded. A closed standard output is not a failed command: what follows is not
//! shown, the command carries on (a cycle to its end, its record written) and exits with the
//! code it would have had.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `text` to standard output as is; nothing once the reader has gone.
pub fn write(text: &str) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        // The reader closed the pipe (or the terminal went): stop writing, carry on.
        tracing::debug!("standard output closed: {e}");
        CLOSED.store(true, Ordering::Relaxed);
    }
}

/// Writes `text` and a newline (see [`write`]).
pub fn line(text: &str) {
    write(&format!("{text}\n"));
}
