//! The `train_images` job (VolSDF, NeuS, NeRF): a thin wrapper over `nsr_train::images`, which holds the flow.

use anyhow::Result;
use nsr_train::images::{ImagesConfig, train_images};
use std::path::Path;

/// Trains the config and prints where everything went.
pub fn run(cfg: ImagesConfig, out: &Path) -> Result<()> {
    let s = train_images(&cfg, out)?;
    let held = match &s.outcome.held_out {
        Some(e) => format!(", {e}"),
        None => String::new(),
    };
    println!(
        "trained {} epochs ({} steps) in {:.1} s{}: loss {}{held} -> {}",
        s.epochs,
        s.steps,
        s.seconds,
        if s.stopped_by_time { " (stopped by training.max_seconds)" } else { "" },
        s.losses.map_or("n/a (no step taken)".to_string(), |l| format!("{:.5}", l.total)),
        out.display()
    );
    Ok(())
}
