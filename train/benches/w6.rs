//! W6: sphere tracing the trained bunny network, one 256 x 256 frame (SPEC: R = 3, f = 2, up y, 64 iterations),
//! on the network in `tests/data/bunny_points` (or the checkpoint named by `$NSR_W6_CHECKPOINT`, to compare
//! networks).
//!
//! `w6/bunny_frame_256` traces through the occupancy grid (built once, outside the timing; `w6/grid_build` times
//! the build, `w6/bunny_frame_256_with_build` both together); `w6/bunny_frame_256_plain` is the network alone.

use criterion::{Criterion, criterion_group, criterion_main};
use nsr_render::accel::GridSettings;
use nsr_render::config::Turntable;
use nsr_render::{TraceImage, TraceSettings, trace_into};
use nsr_train::points::load_field;
use std::path::PathBuf;
use std::time::Duration;

fn w6(c: &mut Criterion) {
    // As `nsr` runs: freed step memory kept for the next step (see `nsr_autodiff::heap`).
    nsr_autodiff::heap::keep_freed_memory();
    let path = std::env::var_os("NSR_W6_CHECKPOINT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bunny_points"));
    let (field, _) = load_field(&path).expect("the test network");
    let cam = Turntable::POINT_CLOUD.cameras(256, 256).expect("SPEC cameras")[0];
    let settings = TraceSettings { max_iters: 64, ..TraceSettings::default() };
    let mut image = TraceImage::new(cam);
    let fast = field.skipping(GridSettings::default());

    let mut g = c.benchmark_group("w6");
    g.sample_size(10).measurement_time(Duration::from_secs(20)).warm_up_time(Duration::from_secs(2));
    g.bench_function("bunny_frame_256", |b| b.iter(|| trace_into(&fast, &cam, &settings, &mut image)));
    g.bench_function("grid_build", |b| b.iter(|| field.skipping(GridSettings::default())));
    g.bench_function("bunny_frame_256_with_build", |b| {
        b.iter(|| trace_into(&field.skipping(GridSettings::default()), &cam, &settings, &mut image))
    });
    g.bench_function("bunny_frame_256_plain", |b| b.iter(|| trace_into(&field, &cam, &settings, &mut image)));
    g.finish();
}

criterion_group!(benches, w6);
criterion_main!(benches);
