//! SPEC W2: one training step of the `points` config, as the trainer runs it: encode 4096 cloud points and 4096
//! random points in [-4, 4]^3, the distance network (4 frequencies, 6 x 128 ReLU, linear output), surface + 0.1 inter
//! + 0.02 eikonal losses, gradients with respect to every weight, one Adam update (lr 1e-4).
//!
//! `w2/points_step` is the fused step the trainer uses for ReLU networks; `w2/points_step_tape` the same step on the
//! generic tape (reverse over reverse), measured side by side. The cloud is a synthetic sphere (W2 measures compute,
//! not data), so the bench needs no download.
//!
//! `cargo bench -p nsr-train --bench w2`

use criterion::{Criterion, criterion_group, criterion_main};
use nsr_autodiff::optim::Adam;
use nsr_sdf::{Aabb, Vec3};
use nsr_train::model::{Init, NetworkConfig, SdfNetwork};
use nsr_train::points::{Batch, LossWeights, fused_step, tape_step, uniform_points};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use std::hint::black_box;

const BATCH: usize = 4096;

fn bench(c: &mut Criterion) {
    // As `nsr` runs: freed step memory kept for the next step (see `nsr_autodiff::heap`).
    nsr_autodiff::heap::keep_freed_memory();
    let mut rng = Pcg64::seed_from_u64(1);
    let bounds = Aabb::new(Vec3::repeat(-4.0), Vec3::repeat(4.0));
    let random = uniform_points(&mut rng, &bounds, BATCH);
    let mut surface = uniform_points(&mut rng, &Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0)), BATCH);
    for mut r in surface.outer_iter_mut() {
        let n = r.dot(&r).sqrt().max(1e-6);
        r.mapv_inplace(|v| 0.6 * v / n);
    }
    let weights = LossWeights { inter: 0.1, eikonal: 0.02, normal: 0.0 };
    let batch = Batch { surface: surface.view(), normals: None, random: random.view() };
    let net = || SdfNetwork::new(NetworkConfig::spec_points(), Init::Default, &mut Pcg64::seed_from_u64(2)).unwrap();
    let macs = NetworkConfig::spec_points().forward_macs() as f64;
    // Matrix work of the fused step: surface rows forward + backward + weight gradient (3 passes), random rows
    // forward + input gradient + second-order pass + weight gradient (4 passes).
    let gflop = 2.0 * macs * BATCH as f64 * 7.0 / 1e9;
    eprintln!("w2: fused step matrix work {gflop:.2} GFLOP (divide by the median for GFLOP/s)");

    let mut group = c.benchmark_group("w2");
    group.sample_size(20);
    let (mut a, mut adam_a) = (net(), Adam::new(1e-4));
    group.bench_function("points_step", |b| {
        b.iter(|| {
            let l = fused_step(&mut a, &batch, &weights);
            adam_a.step(&mut a.params);
            black_box(l.total)
        })
    });
    let (mut t, mut adam_t) = (net(), Adam::new(1e-4));
    group.bench_function("points_step_tape", |b| {
        b.iter(|| {
            let l = tape_step(&mut t, &batch, &weights);
            adam_t.step(&mut t.params);
            black_box(l.total)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
