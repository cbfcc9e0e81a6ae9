//! Marching cubes over the SPEC torus (radii 1, 0.25) in the cube [-1.5, 1.5]^3 at growing
//! resolutions; peak memory is measured by `cargo run --release -p nsr-render --example marching_cubes_memory`.
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nsr_render::mesh::MarchingCubes;
use nsr_sdf::{Aabb, Vec3, primitives::Torus};

fn marching_cubes(c: &mut Criterion) {
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    let bounds = Aabb::new(Vec3::repeat(-1.5), Vec3::repeat(1.5));
    let mut group = c.benchmark_group("marching_cubes");
    group.sample_size(10);
    for res in [64usize, 128, 256] {
        group.bench_with_input(BenchmarkId::new("torus", res), &res, |b, &res| {
            b.iter(|| MarchingCubes::new(res, bounds).extract(&torus).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, marching_cubes);
criterion_main!(benches);
