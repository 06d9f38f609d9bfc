//! Helpers shared by the CLI's integration tests: run the binary and the exit-code-2
//! one-line-error check. The data folder, scratch folders and PNG decoding come from
//! `voxcast-testkit`.
#![allow(dead_code)] // each test binary uses a different subset

use std::process::{Command, Output};

pub fn voxcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast")).args(args).output().expect("run voxcast")
}

pub fn ok(out: &Output) {
    assert!(out.status.success(), "voxcast failed: {}", String::from_utf8_lossy(&out.stderr));
}

/// A bad request: exit code 2, one line on stderr naming the problem, no panic.
pub fn refused(args: &[&str], needle: &str) {
    let out = voxcast(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: not one line: {err}");
    assert!(
        err.to_lowercase().contains(&needle.to_lowercase()),
        "{args:?}: '{needle}' not in {err}"
    );
}
