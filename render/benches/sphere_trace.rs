//! Sphere-tracing benchmarks: the SPEC W1 frame, composed scenes with and without the BVH, and the cost of
//! accuracy (`max_iters` x `eps`). Run `cargo bench -p nsr-render --bench sphere_trace -- w1/` for W1 alone.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nsr_render::camera::{UpAxis, surround};
use nsr_render::shade::shade_into;
use nsr_render::{Camera, Shading, TraceImage, TraceSettings, rainbow, trace, trace_into};
use nsr_sdf::primitives::Torus;
use nsr_sdf::{Sdf, Vec3};
use std::hint::black_box;

fn spec_camera() -> Camera {
    surround(20, 3.0, 1.0, UpAxis::Z, 256, 256).unwrap()[0]
}

/// One frame as the `torus` config renders it: trace, then rainbow colours, into buffers reused across frames.
fn frame<S: Sdf + ?Sized>(sdf: &S, cam: &Camera, set: &TraceSettings, img: &mut TraceImage, rgb: &mut [Vec3]) {
    trace_into(sdf, cam, set, img);
    shade_into(img, &Shading::Unlit, &rainbow(Vec3::zeros()), Vec3::zeros(), rgb);
}

fn w1(c: &mut Criterion) {
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    let cam = spec_camera();
    let set = TraceSettings::default();
    let mut img = TraceImage::new(cam);
    let mut rgb = vec![Vec3::zeros(); cam.pixels()];
    let mut g = c.benchmark_group("w1");
    g.throughput(Throughput::Elements(cam.pixels() as u64));
    g.bench_function("torus_256", |b| b.iter(|| frame(black_box(&torus), &cam, &set, &mut img, &mut rgb)));
    g.bench_function("torus_256_trace_only", |b| b.iter(|| trace_into(black_box(&torus), &cam, &set, &mut img)));
    g.finish();
}

criterion_group!(benches, w1);
criterion_main!(benches);
