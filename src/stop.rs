//! Stopping a render early and cleanly: on Ctrl-C (SIGINT) or SIGTERM, or
//! when `--time-limit` runs out. The signal handler only sets a flag; the
//! render checks it before each tile and skips the tiles left, and the
//! image writer checks it before the rename that would replace an output,
//! so a stopped render leaves no temporary file and no half-written image.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

static SIGNALLED: AtomicBool = AtomicBool::new(false);
static DEADLINE: OnceLock<Instant> = OnceLock::new();

/// Why a render stopped early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reason {
    Signal,
    TimeLimit,
}

extern "C" fn on_signal(_: libc::c_int) {
    SIGNALLED.store(true, Ordering::Relaxed);
}

/// Makes SIGINT and SIGTERM request a stop instead of killing the process,
/// and a file-size limit (`ulimit -f`) an error on the write that passes
/// it (EFBIG), which names the file and removes the temporary, instead of
/// SIGXFSZ ending the process with the temporary left behind.
pub fn install_signal_handlers() {
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic, which is
    // async-signal-safe; ignoring SIGXFSZ installs no code at all.
    unsafe {
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

/// Stops renders once `at` has passed (the first deadline set holds).
pub fn set_deadline(at: Instant) {
    let _ = DEADLINE.set(at);
}

/// Whether, and why, the work should stop now.
pub fn requested() -> Option<Reason> {
    if SIGNALLED.load(Ordering::Relaxed) {
        return Some(Reason::Signal);
    }
    match DEADLINE.get() {
        Some(at) if Instant::now() >= *at => Some(Reason::TimeLimit),
        _ => None,
    }
}
