//! What the image-training benchmarks share: the shipped config on the lego, and timing steps that each start
//! from the same weights.

use criterion::Bencher;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use nsr_train::RunRng;
use nsr_train::driver::Task;
use nsr_train::images::{ImagesConfig, ImagesTask};
use std::hint::black_box;
use std::path::PathBuf;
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
            for (p, v) in task.params_mut().iter_mut().zip(start) {
                p.value_mut().assign(v);
            }
            let t = Instant::now();
            black_box(task.step(steps, rng));
            adam.step(task.params_mut());
            total += t.elapsed();
        }
        total
    })
}
