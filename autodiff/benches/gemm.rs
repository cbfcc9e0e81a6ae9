//! GEMM throughput of every kernel this CPU can run, on the toolkit's real shapes: the first
//! layer of the points MLP (4096x27 . 27x128), a hidden layer (4096x128 . 128x128), a
//! rendering chunk (131072x128 . 128x128) and the tape's weight gradient (128x4096 . 4096x128,
//! A transposed). Throughput is in FLOP (2 m n k per call), so criterion's "elem/s" reads as
//! FLOP/s. The kernels of one shape run one after another, so a slow spell of a shared host
//! hits neighbours alike; compare ratios within a run.
//!
//! - `gemm/KERNEL/MxKxN`: the general kernel over all cores ([`Kernel::gemm`]);
//! - `gemm_1thread/...`: the same on one thread (GFLOP/s per core);
//! - `rows_packed/...`: the fused schedules' row product on one thread, a 128-row chunk
//!   (the training step's) or 256 (the forward stack's) against a packed 128x128 or 27x128
//!   weight, with bias and ReLU, as they call it;
//! - `at_b/...`: their weight gradient on one thread, `P^T U` over a 128-row chunk.
//!
//! `cargo bench -p nsr-autodiff --bench gemm` (`-- gemm_1thread/` for one group)

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ndarray::Array2;
use nsr_autodiff::gemm::{Epilogue, Kernel};
use std::hint::black_box;

fn filled(shape: (usize, usize)) -> Array2<f32> {
    Array2::from_shape_fn(shape, |(i, j)| ((i * 31 + j * 17) % 101) as f32 / 101.0 - 0.5)
}

fn kernels() -> Vec<Kernel> {
    Kernel::ALL.into_iter().filter(|k| k.available()).collect()
}

fn general(c: &mut Criterion) {
    for (group, parallel) in [("gemm", true), ("gemm_1thread", false)] {
        let mut group = c.benchmark_group(group);
        group.sample_size(20);
        for &(m, k, n, ta) in
            &[(4096, 27, 128, false), (4096, 128, 128, false), (131072, 128, 128, false), (128, 4096, 128, true)]
        {
            let a = if ta { filled((k, m)) } else { filled((m, k)) };
            let b = filled((k, n));
            let mut out = Array2::<f32>::zeros((m, n));
            group.throughput(Throughput::Elements((2 * m * n * k) as u64));
            let label = format!("{m}x{k}x{n}");
            let av = || if ta { a.t() } else { a.view() };
            for kernel in kernels() {
                group.bench_function(BenchmarkId::new(kernel.name(), &label), |bch| {
                    bch.iter(|| {
                        kernel.gemm(1.0, black_box(av()), b.view(), out.view_mut(), Epilogue::default(), parallel)
                    })
                });
            }
        }
        group.finish();
    }
}

fn fused(c: &mut Criterion) {
    let mut group = c.benchmark_group("rows_packed");
    group.sample_size(20);
    for &(m, k, n) in &[(128, 128, 128), (128, 27, 128), (256, 128, 128)] {
        let a = filled((m, k));
        let w = filled((k, n));
        let bias = vec![0.01; n];
        let mut out = Array2::<f32>::zeros((m, n));
        group.throughput(Throughput::Elements((2 * m * n * k) as u64));
        for kernel in kernels() {
            let packed = kernel.pack(w.view());
            let epi = Epilogue { bias: Some(&bias), relu: true, ..Epilogue::default() };
            group.bench_function(BenchmarkId::new(kernel.name(), format!("{m}x{k}x{n}")), |bch| {
                bch.iter(|| kernel.rows_packed(black_box(a.view()), &packed, out.view_mut(), epi))
            });
        }
    }
    group.finish();

    let mut group = c.benchmark_group("at_b");
    group.sample_size(20);
    for &(rows, m, n) in &[(128, 128, 128), (128, 27, 128)] {
        let p = filled((rows, m));
        let u = filled((rows, n));
        let mut out = Array2::<f32>::zeros((m, n));
        group.throughput(Throughput::Elements((2 * rows * m * n) as u64));
        for kernel in kernels() {
            group.bench_function(BenchmarkId::new(kernel.name(), format!("{m}x{rows}x{n}")), |bch| {
                bch.iter(|| kernel.at_b(black_box(p.view()), u.view(), out.view_mut(), Epilogue::ACCUMULATE))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, general, fused);
criterion_main!(benches);
