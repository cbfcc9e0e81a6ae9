//! Sphere-tracing benchmarks: the SPEC W1 frame, composed scenes with and without the BVH, and the cost of
//! accuracy (`max_iters` x `eps`). Run `cargo bench -p nsr-render --bench sphere_trace -- w1/` for W1 alone.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nsr_render::camera::{UpAxis, surround};
use nsr_render::shade::shade_into;
use nsr_render::{Camera, Shading, TraceImage, TraceSettings, rainbow, trace_into};
use nsr_sdf::primitives::Torus;
use nsr_sdf::scene::Scene;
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

/// Composed scenes through the BVH and by brute force (every primitive per query), SPEC camera 0, Lambert.
fn scenes(c: &mut Criterion) {
    let cam = spec_camera();
    let set = TraceSettings::default();
    let mut img = TraceImage::new(cam);
    let mut g = c.benchmark_group("scene");
    g.throughput(Throughput::Elements(cam.pixels() as u64));
    g.sample_size(10);
    let pyramid = Scene::pyramid(5, 0.3).unwrap();
    let mixed1000 = Scene::random_mixed(1000, 0, 1.5).unwrap();
    let mixed10000 = Scene::random_mixed(10000, 0, 1.5).unwrap();
    let cases: [(&str, &Scene); 3] = [("pyramid55", &pyramid), ("mixed1000", &mixed1000), ("mixed10000", &mixed10000)];
    for (name, scene) in cases {
        let brute = scene.brute_force();
        let id = if name == "pyramid55" { format!("{name}_256") } else { format!("{name}_bvh_256") };
        g.bench_function(id, |b| b.iter(|| trace_into(black_box(scene), &cam, &set, &mut img)));
        // Queries per frame, so the cost per query can be compared across scene sizes.
        let queries: u64 = img.iterations.iter().map(|&n| n as u64).sum::<u64>() + 2 * img.hit_count() as u64;
        eprintln!("{name}: {queries} distance queries per frame, {} hits", img.hit_count());
        g.bench_function(format!("{name}_brute_256"), |b| {
            b.iter(|| trace_into(black_box(&brute), &cam, &set, &mut img))
        });
    }
    g.finish();
}

/// What accuracy costs: the W1 frame over `max_iters` x `eps`. The hit error of each setting against the
/// closed form is printed by `cargo test -p nsr-verify --test closed_form -- --nocapture accuracy_sweep`.
fn accuracy(c: &mut Criterion) {
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    let cam = spec_camera();
    let mut img = TraceImage::new(cam);
    let mut g = c.benchmark_group("accuracy");
    for max_iters in [16u32, 32, 64, 128] {
        for eps in [1e-3f32, 1e-4, 1e-5, 1e-6] {
            let set = TraceSettings { max_iters, eps, ..TraceSettings::default() };
            let id = BenchmarkId::new(format!("iters{max_iters}"), format!("eps{eps:e}"));
            g.bench_with_input(id, &set, |b, set| b.iter(|| trace_into(black_box(&torus), &cam, set, &mut img)));
        }
    }
    g.finish();
}

criterion_group!(benches, w1, scenes, accuracy);
criterion_main!(benches);
