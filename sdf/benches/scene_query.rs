//! Distance queries per second on the scenes the configs use: the 55-sphere pyramid and
//! 1000 / 10000 mixed primitives, through the BVH and by brute force, one point at a time
//! (`distance`) and in batches (`distance_batch`). Throughput is in queries (points).
//!
//! Query points are uniform in the cube `[-1.6, 1.6]^3` around the scenes (seeded), the region a
//! sphere tracer's samples fill.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nsr_sdf::scene::Scene;
use nsr_sdf::{Points, Sdf};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

const QUERIES: usize = 4096;

fn points(seed: u64) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let mut r = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut c = || (0..QUERIES).map(|_| 3.2 * r.random::<f32>() - 1.6).collect::<Vec<f32>>();
    (c(), c(), c())
}

fn scene_query(c: &mut Criterion) {
    let scenes = [
        ("pyramid55", Scene::pyramid(5, 0.3).unwrap()),
        ("mixed1000", Scene::random_mixed(1000, 1, 1.5).unwrap()),
        ("mixed10000", Scene::random_mixed(10000, 1, 1.5).unwrap()),
    ];
    let (x, y, z) = points(7);
    let pts = Points::new(&x, &y, &z);
    let mut out = vec![0.0f32; QUERIES];
    let mut g = c.benchmark_group("scene_query");
    g.throughput(Throughput::Elements(QUERIES as u64));
    g.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for (name, scene) in &scenes {
        let (nodes, depth) = scene.bvh_stats();
        let cost: usize = (0..QUERIES).map(|i| scene.query_cost(pts.get(i))).sum();
        eprintln!(
            "{name}: {} shapes, {nodes} BVH nodes, depth {depth}, {:.1} shapes evaluated per BVH query",
            scene.len(),
            cost as f64 / QUERIES as f64
        );
        g.bench_function(BenchmarkId::new("bvh", name), |b| {
            b.iter(|| (0..QUERIES).map(|i| scene.distance(pts.get(i))).fold(0.0f32, |a, d| a + d))
        });
        g.bench_function(BenchmarkId::new("bvh_batch", name), |b| {
            b.iter(|| scene.distance_batch(black_box(pts), &mut out))
        });
        g.bench_function(BenchmarkId::new("brute", name), |b| {
            b.iter(|| (0..QUERIES).map(|i| scene.distance_brute(pts.get(i))).fold(0.0f32, |a, d| a + d))
        });
        g.bench_function(BenchmarkId::new("brute_batch", name), |b| {
            b.iter(|| scene.brute_force().distance_batch(black_box(pts), &mut out))
        });
    }
    g.finish();
}

criterion_group!(benches, scene_query);
criterion_main!(benches);
