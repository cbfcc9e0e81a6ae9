//! W5's fast recipe, `volsdf_fast`: one training step (2048 rays, the samples whose density matters, 2048 eikonal
//! points, one Adam update), the frozen field's occupancy grid, and one 128 x 128 held-out view of the lego
//! (`../shared/data`, or `$NSR_DATA`). Timed from a trained model, `$NSR_W5_CHECKPOINT` (a `volsdf_fast` checkpoint: a
//! step's cost follows the geometry, and a fresh network's thick shell keeps several times the samples of a trained
//! one), timed with that run's own config (its density, sampler and renderer), else after 200 steps from the geometric
//! initialisation of the shipped config. Every timed step starts from the same weights (restored outside the timing);
//! the view is rendered from the checkpoint's own weights, as `nsr render` renders it.
//!
//! `cargo bench -p nsr-train --bench w5`

mod common;

use common::{continue_run, lego_config, restore, snapshot, time_steps};
use criterion::{Criterion, criterion_group, criterion_main};
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::optim::Adam;
use nsr_render::volume::render_image;
use nsr_train::RunRng;
use nsr_train::checkpoint::load_checkpoint;
use nsr_train::driver::Task;
use nsr_train::images::{ImagesConfig, ImagesData, ImagesTask, SavedImages};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Duration;

/// Steps before the timing when no checkpoint is given.
const WARM_UP: u64 = 200;

/// The step count the timed steps claim: past every schedule (all grid levels active).
const TRAINED: u64 = 1 << 40;

/// The task from the checkpoint (with its run's config, reading the data from `shipped`'s directory) or after the
/// warm-up of the shipped config, with its optimiser and generator, and the weights to render: the checkpoint's own,
/// else those after the warm-up. A checkpoint's run continues with its own optimiser ([`continue_run`]) for the
/// few warm-up steps that settle the sample-sized batches.
fn warmed(shipped: ImagesConfig) -> (ImagesTask, Adam<f32>, RunRng, Vec<Array2<f32>>) {
    let out = std::env::temp_dir().join(format!("nsr-w5-{}", std::process::id()));
    let checkpoint = std::env::var_os("NSR_W5_CHECKPOINT").map(|path| {
        let path = std::path::PathBuf::from(path);
        let ckpt = load_checkpoint(&path).expect("NSR_W5_CHECKPOINT loads");
        let run = SavedImages::from_json(&ckpt.task, &path).expect("NSR_W5_CHECKPOINT is an image run");
        (path, ckpt, run.images)
    });
    let cfg = match &checkpoint {
        Some((.., run)) => ImagesConfig {
            data: ImagesData { data_dir: shipped.data.data_dir.clone(), ..run.data.clone() },
            ..run.clone()
        },
        None => shipped,
    };
    let mut rng = RunRng::seed_from_u64(cfg.seed);
    let mut task = ImagesTask::new(&cfg, &out, &mut rng).expect("the volsdf_fast task");
    // The checkpoint's own weights, kept for the render.
    let (mut adam, warm_up, trained) = match &checkpoint {
        Some((path, ckpt, _)) => {
            let adam = continue_run(&mut task, ckpt, path, cfg.training.lr);
            (adam, 3, Some(snapshot(&task)))
        }
        None => (Adam::new(cfg.training.lr), WARM_UP, None),
    };
    for k in 0..warm_up {
        task.step(k, &mut rng);
        adam.step(task.params_mut());
    }
    let render = trained.unwrap_or_else(|| snapshot(&task));
    (task, adam, rng, render)
}

fn w5(c: &mut Criterion) {
    // As `nsr` runs: freed step memory kept for the next step (see `nsr_autodiff::heap`).
    nsr_autodiff::heap::keep_freed_memory();
    let Some(cfg) = lego_config("w5", "volsdf_fast") else { return };
    let mut g = c.benchmark_group("w5");
    g.sample_size(10).measurement_time(Duration::from_secs(20)).warm_up_time(Duration::from_secs(2));
    let (mut task, mut adam, mut rng, render) = warmed(cfg);
    let start = snapshot(&task);
    g.bench_function("volsdf_fast_step", |b| time_steps(b, &mut task, &mut adam, &mut rng, &start, TRAINED));
    restore(&mut task, &render);
    // Building the frozen field (its occupancy grid) once: what `nsr render` and `nsr eval` pay before the first view.
    g.bench_function("image_grid", |b| b.iter(|| black_box(task.frozen())));
    let field = task.frozen();
    let view = &task.data().held_out_views()[0];
    let settings = task.settings();
    g.bench_function("render_view_128", |b| b.iter(|| black_box(render_image(&field, view.camera(), &settings))));
    // The hash encoding alone (no tape), at 32768 points spread over the scene box: the gathers every sample pays.
    let grid = task.network().config().hash_grid.clone().expect("volsdf_fast has a hash grid");
    let table = task.params().get(nsr_train::model::TABLE_NAME).expect("the table").value().clone();
    let mut lcg = 1u64;
    let points = Array2::from_shape_simple_fn((32768, 3), || {
        lcg = lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (lcg >> 40) as f32 / (1u64 << 24) as f32 * 2.4 - 1.2
    });
    let mut out = Array2::zeros((points.nrows(), grid.width()));
    g.bench_function("hash_encode_32k", |b| b.iter(|| grid.encode_into(table.view(), points.view(), out.view_mut())));
    g.finish();
}

criterion_group!(benches, w5);
criterion_main!(benches);
