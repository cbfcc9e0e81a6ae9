//! Per-op cost of the tape on tiny tensors (1x1 and 4x4), recorded and in no-grad mode, and
//! a backward pass over a chain: what an op costs when there is almost no arithmetic, so users
//! know when batching matters.
//!
//! `cargo bench -p nsr-autodiff --bench tape`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ndarray::Array2;
use nsr_autodiff::{Tape, grad};
use std::hint::black_box;

const CHAIN: usize = 100;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("tape");
    // Each link of the chain is two ops (mul, sin): throughput counts ops.
    group.throughput(Throughput::Elements(2 * CHAIN as u64));
    for n in [1usize, 4] {
        let x0 = Array2::<f32>::from_elem((n, n), 0.5);
        group.bench_function(BenchmarkId::new("forward_recorded_100_ops", n), |b| {
            b.iter(|| {
                let tape = Tape::new();
                let mut x = tape.var(x0.clone());
                for _ in 0..CHAIN {
                    x = x.mul(&x).sin();
                }
                black_box(x.sum().item())
            })
        });
        group.bench_function(BenchmarkId::new("forward_no_grad_100_ops", n), |b| {
            b.iter(|| {
                let tape = Tape::new();
                let mut x = tape.var(x0.clone());
                tape.no_grad(|| {
                    for _ in 0..CHAIN {
                        x = x.mul(&x).sin();
                    }
                });
                black_box(x.sum().item())
            })
        });
        group.bench_function(BenchmarkId::new("forward_backward_100_ops", n), |b| {
            b.iter(|| {
                let tape = Tape::new();
                let x = tape.var(x0.clone());
                let mut y = x.clone();
                for _ in 0..CHAIN {
                    y = y.mul(&y).sin();
                }
                black_box(grad(&[&y.sum()], &[&x], false).unwrap())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
