//! Progress reporting on stderr: a bar on a terminal, a few plain lines
//! otherwise, nothing when quiet. Only renders that last more than a moment
//! report at all, so quick renders and test logs stay clean.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProgressMode {
    /// A bar if stderr is a terminal, plain lines if not.
    Auto,
    Quiet,
}

/// How long a render must run before it reports anything.
const QUIET_PERIOD: Duration = Duration::from_millis(700);

pub struct Progress {
    mode: ProgressMode,
    terminal: bool,
    total: u64,
    done: AtomicU64,
    start: Instant,
    state: Mutex<State>,
}

struct State {
    bar: Option<ProgressBar>,
    /// Last quarter printed in plain mode.
    last_quarter: u64,
}

impl Progress {
    pub fn new(mode: ProgressMode, total: u64) -> Self {
        Progress {
            mode,
            terminal: std::io::stderr().is_terminal(),
            total: total.max(1),
            done: AtomicU64::new(0),
            start: Instant::now(),
            state: Mutex::new(State {
                bar: None,
                last_quarter: 0,
            }),
        }
    }

    /// Called once per finished unit of work (a tile), from any thread.
    pub fn advance(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if self.mode == ProgressMode::Quiet || self.start.elapsed() < QUIET_PERIOD {
            return;
        }
        let Ok(mut state) = self.state.lock() else {
            return;
        };
        if self.terminal {
            let bar = state.bar.get_or_insert_with(|| {
                // Created late (after the quiet period): give it the real start so
                // its rate and ETA are right.
                let bar = ProgressBar::new(self.total).with_elapsed(self.start.elapsed());
                if let Ok(style) = ProgressStyle::with_template("rendering [{bar:40}] {percent:>3}% {elapsed} elapsed")
                {
                    bar.set_style(style.progress_chars("=> "));
                }
                bar
            });
            bar.set_position(done);
        } else {
            let quarter = done * 4 / self.total;
            if quarter > state.last_quarter && quarter < 4 {
                state.last_quarter = quarter;
                eprintln!(
                    "rendering: {}% ({:.1} s)",
                    quarter * 25,
                    self.start.elapsed().as_secs_f32()
                );
            }
        }
    }

    pub fn finish(&self) {
        if let Ok(state) = self.state.lock()
            && let Some(bar) = &state.bar
        {
            bar.finish_and_clear();
        }
    }
}
