//! The `points` job's fixtures: a tiny sphere cloud and the smallest settings that run every stage. Shared by the
//! CLI tests and `examples/kill_storm.rs`; each uses a part of it.
#![allow(dead_code)]

use super::runs::RunFiles;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The `nsr` binary `bin`, run from the repository root (where `configs/` is).
pub fn command(bin: &Path) -> Command {
    let mut c = Command::new(bin);
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// The `nsr` binary cargo built for this test.
#[cfg(test)]
pub fn nsr() -> Command {
    command(Path::new(env!("CARGO_BIN_EXE_nsr")))
}

/// An empty folder of its own for test `name` of this process.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nsr-points-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 800 points on a sphere of radius 0.6 (a Fibonacci lattice), as `dir/sphere.xyz`.
pub fn sphere_cloud(dir: &Path) {
    let n = 800;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let text: String = (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).sqrt();
            let t = golden * i as f64;
            format!("{} {} {}\n", 0.6 * r * t.cos() + 0.2, 0.6 * y, 0.6 * r * t.sin())
        })
        .collect();
    std::fs::write(dir.join("sphere.xyz"), text).unwrap();
}

/// Steps per epoch of [`small_args`]: 400 training points (every second of 800) in batches of 200.
pub const SMALL_STEPS_PER_EPOCH: u64 = 2;

/// A small but complete run on the cloud in `dir`, written to `dir`: every stage of the real pipeline on a tiny
/// network; `extra` overrides come last, so they win.
pub fn small_args(dir: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "--config-name",
        "points",
        "--out",
        dir.to_str().unwrap(),
        &format!("data.data_dir={}", dir.display()),
        "data.point_cloud_path=sphere.xyz",
        "data.image_size=[32,32]",
        "training.num_epochs=6",
        "training.batch_size=200",
        "training.lr=0.001",
        "training.pretrain_iters=20",
        "training.render_interval=3",
        "training.checkpoint_interval=1",
        "training.mesh_resolution=24",
        "implicit_function.n_layers_distance=2",
        "implicit_function.n_hidden_neurons_distance=32",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

/// The checkpoint folder of a run written to `dir`.
pub fn checkpoints(dir: &Path) -> PathBuf {
    dir.join("checkpoints/points")
}

/// The checkpoint folder and summary of a run written to `dir`.
pub fn run_files(dir: &Path) -> RunFiles {
    RunFiles { checkpoints: checkpoints(dir), summary: dir.join("part_2_summary.json") }
}

/// The summary JSON of a run written to `dir`.
pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("part_2_summary.json")).unwrap()).unwrap()
}
