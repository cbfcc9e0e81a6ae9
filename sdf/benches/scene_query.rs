//! Distance queries per second on the scenes the configs use: the 55-sphere pyramid and
//! 1000 / 10000 mixed primitives, through the BVH and by brute force, one point at a time
//! (`distance`) and in batches (`distance_batch`). Throughput is in queries (points).
//!
//! Query points are uniform in the cube `[-1.6, 1.6]^3` around the scenes (seeded), the region a
//! sphere tracer's samples fill: `*/random` takes them in random order; `*/coherent` takes them
//! in clusters of 8 within 0.02 of each other, as a tile of neighbouring rays gives them (the
//! case the batch path's packet traversal is for).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nsr_sdf::scene::Scene;
use nsr_sdf::{Points, Sdf};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

const QUERIES: usize = 4096;

fn points(seed: u64, coherent: bool) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let mut r = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
    let mut centre = [0.0f32; 3];
    for i in 0..QUERIES {
        if !coherent || i % 8 == 0 {
            centre = [0, 1, 2].map(|_| 3.2 * r.random::<f32>() - 1.6);
        }
        let j = if coherent { 0.02 } else { 0.0 };
        x.push(centre[0] + j * r.random::<f32>());
        y.push(centre[1] + j * r.random::<f32>());
        z.push(centre[2] + j * r.random::<f32>());
    }
    (x, y, z)
}

fn scene_query(c: &mut Criterion) {
    let scenes = [
        ("pyramid55", Scene::pyramid(5, 0.3).unwrap()),
        ("mixed1000", Scene::random_mixed(1000, 1, 1.5).unwrap()),
        ("mixed10000", Scene::random_mixed(10000, 1, 1.5).unwrap()),
    ];
    let (x, y, z) = points(7, false);
    let pts = Points::new(&x, &y, &z);
    let (cx, cy, cz) = points(8, true);
    let coherent = Points::new(&cx, &cy, &cz);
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
        g.bench_function(BenchmarkId::new("bvh_batch", format!("{name}/random")), |b| {
            b.iter(|| scene.distance_batch(black_box(pts), &mut out))
        });
        g.bench_function(BenchmarkId::new("bvh_batch", format!("{name}/coherent")), |b| {
            b.iter(|| scene.distance_batch(black_box(coherent), &mut out))
        });
        g.bench_function(BenchmarkId::new("brute", name), |b| {
            b.iter(|| (0..QUERIES).map(|i| scene.distance_brute(pts.get(i))).fold(0.0f32, |a, d| a + d))
        });
        g.bench_function(BenchmarkId::new("brute_batch", format!("{name}/random")), |b| {
            b.iter(|| scene.brute_force().distance_batch(black_box(pts), &mut out))
        });
    }
    g.finish();
}

criterion_group!(benches, scene_query);
criterion_main!(benches);
