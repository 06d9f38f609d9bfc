//! Progress on stderr for long work (render, bench, convert): a bar where the work counts
//! its steps, a spinner where it does not. Only when stderr is a terminal, and only once the
//! work has run for [`DELAY`], so short runs, tests and pipes see nothing.

use std::io::IsTerminal;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How long work runs before its progress shows.
pub const DELAY: Duration = Duration::from_secs(1);

/// A bar or spinner, hidden until [`DELAY`] has passed; cleared when finished or dropped.
pub struct Progress {
    bar: ProgressBar,
    stop: Option<Sender<()>>,
    reveal: Option<JoinHandle<()>>,
}

impl Progress {
    /// A bar of `len` steps of `unit` (`{pos}/{len} unit`), or `None` when stderr is not a
    /// terminal.
    pub fn bar(len: u64, unit: &str) -> Option<Progress> {
        let template = format!("{{bar:40}} {{pos}}/{{len}} {unit} {{elapsed}}");
        Progress::start(Some(len), &template)
    }

    /// A spinner saying `what` (for work that counts no steps), or `None` when stderr is
    /// not a terminal.
    pub fn spinner(what: &str) -> Option<Progress> {
        Progress::start(None, &format!("{{spinner}} {what} {{elapsed}}"))
    }

    fn start(len: Option<u64>, template: &str) -> Option<Progress> {
        if !std::io::stderr().is_terminal() {
            return None;
        }
        let bar = ProgressBar::with_draw_target(len, ProgressDrawTarget::hidden());
        let fallback = if len.is_some() {
            ProgressStyle::default_bar()
        } else {
            ProgressStyle::default_spinner()
        };
        bar.set_style(ProgressStyle::with_template(template).unwrap_or(fallback));
        // A timer thread shows it after the delay, unless the work finished first; the
        // steady tick keeps a spinner and the elapsed time moving.
        let (stop, stopped) = mpsc::channel::<()>();
        let shown = bar.clone();
        let reveal = std::thread::spawn(move || {
            if stopped.recv_timeout(DELAY) == Err(RecvTimeoutError::Timeout) {
                shown.set_draw_target(ProgressDrawTarget::stderr());
                shown.enable_steady_tick(Duration::from_millis(100));
            }
        });
        Some(Progress { bar, stop: Some(stop), reveal: Some(reveal) })
    }

    /// Sets the steps done (and the total, which some work learns as it goes).
    pub fn set(&self, done: u64, total: u64) {
        self.bar.set_length(total);
        self.bar.set_position(done);
    }

    /// One more step done.
    pub fn inc(&self) {
        self.bar.inc(1);
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(reveal) = self.reveal.take() {
            let _ = reveal.join();
        }
        self.bar.finish_and_clear();
    }
}

/// Sets `progress`'s steps, where there is one.
pub fn set(progress: &Option<Progress>, done: u64, total: u64) {
    if let Some(p) = progress {
        p.set(done, total);
    }
}
