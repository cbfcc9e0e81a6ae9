//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared data directory: `$NSR_DATA`, else `<repo>/../shared/data`. `None` (after saying so
/// on stderr, so a skipped test is visible with `--nocapture`) when it is absent.
pub fn data_dir(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("NSR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED {test}: data directory {} not found (set NSR_DATA)", dir.display());
        None
    }
}
