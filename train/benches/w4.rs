//! SPEC W4: one `volsdf` training step at 128 x 128 on the lego (`../shared/data`, or `$NSR_DATA`): 1024 rays x 128
//! samples + 1024 eikonal points, the course's networks and losses, one Adam update, after the course's 1000 steps
//! of sphere pretraining and 3 warm-up steps. Every timed step starts from the same weights (restored between
//! iterations, outside the timing), so the skipping step's cost, which follows the geometry, does not drift as
//! the benchmark trains.
//!
//! `w4/volsdf_step_plain` puts every sample on the tape, as the course does (`sampler.skip_empty=false`);
//! `w4/volsdf_step` is the default, which evaluates only the samples whose density matters; `w4/render_view_128`
//! renders a held-out view without gradients (empty space skipped, early termination). `$NSR_W4_CHECKPOINT` names
//! an image-training checkpoint to measure from instead of the pretrained sphere (a model part-way through
//! training keeps a different number of samples): its run's optimiser takes the warm-up steps, and the view is
//! rendered from the checkpoint's own weights, as `nsr render` renders it.
//!
//! `cargo bench -p nsr-train --bench w4`

mod common;

use common::{continue_run, lego_config, restore, snapshot, time_steps};
use criterion::{Criterion, criterion_group, criterion_main};
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use nsr_render::volume::render_image;
use nsr_train::RunRng;
use nsr_train::checkpoint::load_checkpoint;
use nsr_train::driver::Task;
use nsr_train::images::{ImagesConfig, ImagesTask};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Duration;

/// Pretraining steps before the timing: the course's.
const PRETRAIN: usize = 1000;

/// The task after pretraining (or from the checkpoint, with its run's optimiser) and warm-up, with its optimiser
/// and generator, and the weights to render: the checkpoint's own, else those after the warm-up.
fn warmed(cfg: &ImagesConfig) -> (ImagesTask, Adam<f32>, RunRng, Vec<Array2<f32>>) {
    let mut rng = RunRng::seed_from_u64(cfg.seed);
    let out = std::env::temp_dir().join(format!("nsr-w4-{}", std::process::id()));
    let mut task = ImagesTask::new(cfg, &out, &mut rng).expect("the volsdf task");
    // From a checkpoint, its own weights, kept for the render.
    let (mut adam, trained) = match std::env::var_os("NSR_W4_CHECKPOINT") {
        Some(path) => {
            let path = std::path::PathBuf::from(path);
            let ckpt = load_checkpoint(&path).expect("NSR_W4_CHECKPOINT loads");
            let adam = continue_run(&mut task, &ckpt, &path, cfg.training.lr);
            (adam, Some(snapshot(&task)))
        }
        None => {
            let mut pre = Adam::new(cfg.training.lr);
            for _ in 0..PRETRAIN {
                task.pretrain_step(&mut rng);
                pre.step(task.params_mut());
            }
            (Adam::new(cfg.training.lr), None)
        }
    };
    for _ in 0..3 {
        task.step(0, &mut rng);
        adam.step(task.params_mut());
    }
    let render = trained.unwrap_or_else(|| snapshot(&task));
    (task, adam, rng, render)
}

fn w4(c: &mut Criterion) {
    // As `nsr` runs: freed step memory kept for the next step (see `nsr_autodiff::heap`).
    nsr_autodiff::heap::keep_freed_memory();
    let mut g = c.benchmark_group("w4");
    g.sample_size(10).measurement_time(Duration::from_secs(30)).warm_up_time(Duration::from_secs(2));
    for (name, skip) in [("volsdf_step_plain", false), ("volsdf_step", true)] {
        let Some(mut cfg) = lego_config("w4", "volsdf") else { return };
        cfg.sampler.skip_empty = skip;
        let (mut task, mut adam, mut rng, render) = warmed(&cfg);
        let start = snapshot(&task);
        g.bench_function(name, |b| time_steps(b, &mut task, &mut adam, &mut rng, &start, 0));
        if skip {
            restore(&mut task, &render);
            let field = task.frozen();
            let view = &task.data().held_out_views()[0];
            let settings = task.settings();
            g.bench_function("render_view_128", |b| {
                b.iter(|| black_box(render_image(&field, view.camera(), &settings)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, w4);
criterion_main!(benches);
