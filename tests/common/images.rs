//! The image tasks' fixtures: a tiny dataset of the analytic torus and the smallest training settings.

use super::runs::RunFiles;
use std::path::Path;

/// Side of the dataset's views, pixels.
pub const SIZE: u32 = 16;

/// `nsr dataset` arguments writing 8 training and 3 test views of the torus, 16x16, to `data`.
pub fn dataset_args(data: &Path) -> Vec<String> {
    let size = SIZE.to_string();
    let args = ["dataset", "--config-name", "torus", "--out", data.to_str().unwrap(), "--views", "8", "--test-views"];
    args.into_iter().chain(["3", "--size", &size, &size]).map(String::from).collect()
}

/// A tiny image-training run of `config` on the dataset in `data`, into `out` (one epoch, every 4th view held out,
/// 16 samples a ray); `network` overrides come last.
pub fn training_args(config: &str, data: &Path, out: &Path, network: &[&str]) -> Vec<String> {
    let data_dir = format!("data.data_dir={}", data.parent().unwrap().display());
    let dataset = format!("data.dataset_path={}", data.file_name().unwrap().to_str().unwrap());
    let mut args = vec!["--config-name", config, "--out", out.to_str().unwrap(), &data_dir, &dataset];
    args.extend([
        "data.image_size=[16,16]",
        "data.holdout_every=4",
        "training.num_epochs=1",
        "training.batch_size=64",
        "training.render_interval=0",
        "training.pretrain_iters=0",
        "sampler.n_pts_per_ray=16",
    ]);
    args.extend(network);
    args.into_iter().map(String::from).collect()
}

/// The checkpoint folder and summary of an image-training run written to `out`.
pub fn run_files(out: &Path) -> RunFiles {
    RunFiles { checkpoints: out.join("checkpoints/images"), summary: out.join("part_3_summary.json") }
}

/// The network overrides of a tiny VolSDF: a 2 x 16 trunk, a colour head of 16, geometric initialisation (so a
/// surface shows after a handful of steps) and a 16-cell mesh.
pub const TINY_VOLSDF: [&str; 5] = [
    "training.init={type: geometric, radius: 1.0}",
    "training.mesh_resolution=16",
    "implicit_function.n_layers_distance=2",
    "implicit_function.n_hidden_neurons_distance=16",
    "implicit_function.n_hidden_neurons_color=16",
];
