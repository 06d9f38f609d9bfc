//! Work done with the interpreter free: the GIL is released (other Python threads run), and
//! Ctrl-C stops the work — the signal is polled every [`POLL`] while a worker thread runs
//! it, and the library's cancellation flag is set when one arrives.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// How often a running render looks for Ctrl-C.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a worker thread with the GIL released, handing it the cancellation flag.
/// A signal (Ctrl-C: `KeyboardInterrupt`) sets the flag and is the error returned once the
/// work has stopped; a panic in the work is a `RuntimeError`, not a crash.
pub fn detached<R: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> R + Send,
) -> PyResult<R> {
    let cancel = AtomicBool::new(false);
    let (result, signal) = py.detach(|| {
        std::thread::scope(|scope| {
            let (done, finished) = channel::<()>();
            let cancel = &cancel;
            let worker = scope.spawn(move || {
                let out = work(cancel);
                let _ = done.send(());
                out
            });
            let mut signal = None;
            while let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(POLL) {
                if signal.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        cancel.store(true, Ordering::Relaxed);
                        signal = Some(e);
                    }
                }
            }
            (worker.join(), signal)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    result.map_err(|_| PyRuntimeError::new_err("voxcast failed inside (a bug: please report it)"))
}
