//! GEMM throughput on the toolkit's real shapes: the first layer of the points MLP
//! (4096x27 . 27x128), a hidden layer (4096x128 . 128x128), a rendering chunk
//! (131072x128 . 128x128) and the weight gradient (128x4096 . 4096x128). Throughput is in
//! FLOP (2 m n k per call), so criterion's "elem/s" reads as FLOP/s.
//!
//! `cargo bench -p nsr-autodiff --bench gemm`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ndarray::Array2;
use nsr_autodiff::gemm;
use std::hint::black_box;

fn filled(shape: (usize, usize)) -> Array2<f32> {
    Array2::from_shape_fn(shape, |(i, j)| ((i * 31 + j * 17) % 101) as f32 / 101.0 - 0.5)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("gemm");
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
        #[cfg(target_arch = "x86_64")]
        if gemm::avx512::available() {
            group.bench_function(BenchmarkId::new("avx512", &label), |bch| {
                bch.iter(|| gemm::avx512::sgemm(1.0, black_box(av()), b.view(), 0.0, out.view_mut()))
            });
        }
        group.bench_function(BenchmarkId::new("matrixmultiply_1thread", &label), |bch| {
            bch.iter(|| gemm::sgemm_portable(1.0, black_box(av()), b.view(), 0.0, out.view_mut()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
