//! Peak memory (and page faults) of a child process, as the operating system measures it.
//!
//! The one `unsafe` call of this crate: `wait4`, which reaps the child and fills in its
//! resource usage (`ru_maxrss`, its peak resident set in KiB on Linux).
#![allow(unsafe_code)]

use std::io::Read;
use std::os::unix::process::ExitStatusExt;
use std::process::{Command, ExitStatus, Stdio};

/// What [`run_measured`] gives: the exit status, the output and the peak resident memory.
#[derive(Debug)]
pub struct Measured {
    /// How the child ended.
    pub status: ExitStatus,
    /// Its standard output.
    pub stdout: Vec<u8>,
    /// Its standard error.
    pub stderr: Vec<u8>,
    /// Its peak resident memory in bytes (`ru_maxrss` of `wait4`).
    pub peak_bytes: u64,
    /// The page faults it took without reading a file (`ru_minflt`): pages touched afresh.
    pub minor_faults: u64,
}

/// Runs `command` to its end with its output captured, and measures its peak resident
/// memory (of that child alone, whatever else the test process runs).
pub fn run_measured(command: &mut Command) -> std::io::Result<Measured> {
    let mut child = command.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn()?;
    let (mut out, mut err) = (child.stdout.take(), child.stderr.take());
    let reader = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        if let Some(e) = err.as_mut() {
            let _ = e.read_to_end(&mut bytes);
        }
        bytes
    });
    let mut stdout = Vec::new();
    if let Some(o) = out.as_mut() {
        o.read_to_end(&mut stdout)?;
    }
    let stderr = reader.join().unwrap_or_default();
    let pid = child.id() as libc::pid_t;
    let mut status: libc::c_int = 0;
    // SAFETY: `usage` is a plain C struct that wait4 fills in; `pid` is our own child, not
    // yet reaped (std's `Child` never waits on its own), so wait4 reaps exactly it.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let reaped = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    if reaped != pid {
        return Err(std::io::Error::last_os_error());
    }
    let peak_bytes = (usage.ru_maxrss.max(0) as u64) * 1024;
    let minor_faults = usage.ru_minflt.max(0) as u64;
    Ok(Measured { status: ExitStatus::from_raw(status), stdout, stderr, peak_bytes, minor_faults })
}
