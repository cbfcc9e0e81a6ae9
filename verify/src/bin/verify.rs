//! `verify`: traces every fixture view with the toolkit's sphere tracer, compares it with the references and
//! prints the table (view, reference, max and mean error, tolerance, pass). Exits non-zero if any row fails.
//!
//! Usage: `verify [FIXTURE_DIR]` (default: the committed `verify/fixtures`).

use anyhow::{Result, bail};
use nsr_verify::fixture::{ViewFixture, default_dir, scenes_json, view_dirs};
use nsr_verify::spec::{Build, ScenesFile};
use nsr_verify::{compare, table};
use std::path::PathBuf;

fn main() -> Result<()> {
    let root = std::env::args().nth(1).map(PathBuf::from).unwrap_or_else(default_dir);
    let scenes = ScenesFile::load(&scenes_json())?;
    let mut rows = Vec::new();
    for dir in view_dirs(&root)? {
        let view = ViewFixture::load(&dir)?;
        for build in [Build::Ops, Build::Bvh] {
            rows.extend(compare::check_view(&view, &scenes, build)?);
        }
    }
    print!("{}", table(&rows));
    if rows.iter().any(|r| !r.pass) {
        bail!("some comparisons failed");
    }
    Ok(())
}
