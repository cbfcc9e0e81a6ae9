//! Helpers shared by the CLI tests (each test binary uses a part of them).
#![allow(dead_code)]

pub mod images;
pub mod points;
pub mod runs;
pub mod storm;

use std::process::{Command, Output};

/// Runs the `nsr` binary with `args` from the package root.
pub fn nsr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nsr")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

/// Runs `nsr` with `args`, asserts that it succeeded and returns its stdout.
pub fn ok(args: &[&str]) -> String {
    let out = nsr(args);
    assert!(out.status.success(), "args {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts a clean failure of `out` (from running `args`): exit code 2, one line on stderr containing every
/// `needle`, no panic.
pub fn assert_one_line_error(out: &Output, args: &[impl std::fmt::Debug], needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "args {args:?}: expected one line, got {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "args {args:?}: `{n}` missing from {err}");
    }
}
