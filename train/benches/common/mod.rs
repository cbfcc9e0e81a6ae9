//! What the image-training benchmarks share: the shipped config on the lego, and timing steps that each start
//! from the same weights.

use criterion::Bencher;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use nsr_train::RunRng;
use nsr_train::checkpoint::{Checkpoint, load_params, restore_adam};
use nsr_train::driver::Task;
use nsr_train::images::{ImagesConfig, ImagesTask};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The shipped config `name` reading the lego from `$NSR_DATA` (else `../shared/data`); none, with a message,
/// when the dataset is absent.
pub fn lego_config(bench: &str, name: &str) -> Option<ImagesConfig> {
    let data = std::env::var_os("NSR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    if !data.join("lego/transforms_train.json").is_file() {
        eprintln!("{bench}: skipped, no lego dataset under {} (set NSR_DATA)", data.display());
        return None;
    }
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../configs/{name}.yaml"));
    let yaml = std::fs::read_to_string(path).expect("a shipped config");
    let mut cfg: ImagesConfig = serde_yaml_ng::from_str(&yaml).expect("the shipped config parses");
    cfg.data.data_dir = data;
    Some(cfg)
}

/// Times `iters` steps (the step count `steps` handed to each), each from the weights `start` (restored outside
/// the timing), with its Adam update.
pub fn time_steps(
    b: &mut Bencher<'_>,
    task: &mut ImagesTask,
    adam: &mut Adam<f32>,
    rng: &mut RunRng,
    start: &[Array2<f32>],
    steps: u64,
) {
    b.iter_custom(|iters| {
        let mut total = Duration::ZERO;
        for _ in 0..iters {
            restore(task, start);
            let t = Instant::now();
            black_box(task.step(steps, rng));
            adam.step(task.params_mut());
            total += t.elapsed();
        }
        total
    })
}

/// Loads `ckpt`'s weights (read from `path`) into `task` and returns the run's optimiser as it stood there, so
/// warm-up steps from a checkpoint move the weights as the run's next steps would. (A fresh Adam's first steps
/// move every weight by about the learning rate: from a trained model, a different and thicker surface.)
pub fn continue_run(task: &mut ImagesTask, ckpt: &Checkpoint, path: &Path, lr: f32) -> Adam<f32> {
    load_params(task.params_mut(), &ckpt.weights, path).expect("the checkpoint's networks fit the task");
    match &ckpt.training {
        Some(t) => restore_adam(&t.adam, &t.moments, task.params(), path).expect("the run's optimiser state"),
        None => Adam::new(lr),
    }
}

/// The task's parameter values.
pub fn snapshot(task: &ImagesTask) -> Vec<Array2<f32>> {
    task.params().iter().map(|p| p.value().clone()).collect()
}

/// Sets the task's parameters to `values` (a [`snapshot`]).
pub fn restore(task: &mut ImagesTask, values: &[Array2<f32>]) {
    for (p, v) in task.params_mut().iter_mut().zip(values) {
        p.value_mut().assign(v);
    }
}
