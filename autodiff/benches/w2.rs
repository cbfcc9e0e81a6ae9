//! The parts of SPEC W2 that live in this crate: one training step of the `points` config on the generic tape
//! beside the hand-scheduled fused pass (group `fused`), and the MLP's no-grad forward over a 131072-point
//! rendering chunk, encoding precomputed (group `mlp`: 22.4 GFLOP per call). The trainer's full step, encoding
//! included, is `w2/points_step` in `nsr-train`'s benches.
//!
//! Network (SPEC `points`): harmonic encoding with 4 frequencies (27 inputs), 6 hidden layers of
//! 128 with ReLU, a linear output. Step: 4096 surface points (loss mean |d|) and 4096 random
//! points in [-4, 4]^3 (inter term 0.1 mean exp(-100 |d|), eikonal term 0.02 mean | |grad d| - 1 |),
//! gradients of the total with respect to all weights, then one `autodiff::optim::Adam` update
//! (lr 1e-4).
//!
//! Group `fused`: the same step on the hand-scheduled path ([`fused::step`]) minus the encoding (features precomputed; the eikonal term on
//! `dd/dE` directly), with the tape's full step measured beside it in the same run. Its
//! throughput counts the step's GEMM FLOPs (7 passes of 4096 rows through the network).
//!
//! `cargo bench -p nsr-autodiff --bench w2` (`-- fused/` for the fused group alone)

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use nsr_autodiff::fused::{self, Dense, ReluMlp};
use nsr_autodiff::optim::Adam;
use nsr_autodiff::{ParamSet, Tape, Var, concat, grad};
use std::hint::black_box;

const FREQS: usize = 4;
const HIDDEN: usize = 128;
const LAYERS: usize = 6;
const BATCH: usize = 4096;

/// A small deterministic generator (xorshift) so the bench needs no extra crates.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
    }
    fn array(&mut self, shape: (usize, usize), lo: f32, hi: f32) -> Array2<f32> {
        Array2::from_shape_simple_fn(shape, || self.uniform(lo, hi))
    }
}

fn model(rng: &mut Rng) -> ParamSet<f32> {
    let mut ps = ParamSet::new();
    let mut fan_in = 3 * (1 + 2 * FREQS);
    for l in 0..=LAYERS {
        let out = if l == LAYERS { 1 } else { HIDDEN };
        let bound = (6.0 / fan_in as f32).sqrt();
        ps.add(format!("layer{l}.weight"), rng.array((fan_in, out), -bound, bound)).unwrap();
        ps.add(format!("layer{l}.bias"), rng.array((1, out), -0.01, 0.01)).unwrap();
        fan_in = out;
    }
    ps
}

fn encode(x: &Var<f32>) -> Var<f32> {
    let mut parts = vec![x.clone()];
    for k in 0..FREQS {
        let s = x.scale((1u32 << k) as f32);
        parts.push(s.sin());
        parts.push(s.cos());
    }
    concat(&parts.iter().collect::<Vec<_>>(), 1)
}

fn mlp(x: &Var<f32>, w: &[Var<f32>]) -> Var<f32> {
    let mut h = encode(x);
    for l in 0..=LAYERS {
        h = h.linear(&w[2 * l], &w[2 * l + 1], l < LAYERS);
    }
    h
}

fn step(ps: &mut ParamSet<f32>, adam: &mut Adam<f32>, surface: &Array2<f32>, random: &Array2<f32>) -> f32 {
    let tape = Tape::new();
    let w = ps.leaves(&tape);
    let d_surf = mlp(&tape.constant(surface.clone()), &w);
    let xe = tape.var(random.clone());
    let d_eik = mlp(&xe, &w);
    let [g] = grad(&[&d_eik.sum()], &[&xe], true).unwrap().try_into().unwrap();
    let surface_loss = d_surf.abs().mean();
    let inter = d_eik.abs().scale(-100.0).exp().mean();
    let eikonal = g.norm(1).shift(-1.0).abs().mean();
    let loss = surface_loss.add(&inter.scale(0.1)).add(&eikonal.scale(0.02));
    let grads = grad(&[&loss], &w.iter().collect::<Vec<_>>(), false).unwrap();
    drop(w);
    ps.zero_grad();
    ps.accumulate(&grads);
    adam.step(ps);
    loss.item()
}

/// The points loss's cotangents by hand: d/dd of mean |d| (surface rows), of 0.1 mean exp(-100 |d|) (eikonal
/// rows), and of 0.02 mean | |G| - 1 | with respect to G.
struct PointsLoss {
    ns: f32,
    ne: f32,
}

impl fused::RowCotangents for PointsLoss {
    fn value_rows(&self, _: std::ops::Range<usize>, d: &[f32], cot_d: &mut [f32]) {
        cot_d.iter_mut().zip(d).for_each(|(c, d)| *c = d.signum() / self.ns);
    }

    fn gradient_rows(
        &self,
        _: std::ops::Range<usize>,
        d: &[f32],
        grad: ArrayView2<'_, f32>,
        cot_d: &mut [f32],
        mut cot_grad: ArrayViewMut2<'_, f32>,
    ) {
        cot_d.iter_mut().zip(d).for_each(|(c, d)| *c = -10.0 * (-100.0 * d.abs()).exp() * d.signum() / self.ne);
        for (g, mut c) in grad.rows().into_iter().zip(cot_grad.rows_mut()) {
            let norm = g.dot(&g).sqrt();
            let k = 0.02 * (norm - 1.0).signum() / (self.ne * norm.max(1e-12));
            c.zip_mut_with(&g, |c, &g| *c = k * g);
        }
    }
}

/// One fused step: forward, the cotangents chunk by chunk, backward, Adam.
fn fused_step(
    ps: &mut ParamSet<f32>,
    adam: &mut Adam<f32>,
    es: &Array2<f32>,
    ee: &Array2<f32>,
    grads: &mut [Array2<f32>],
) -> f32 {
    let mlp = ReluMlp {
        layers: (0..=LAYERS)
            .map(|l| (ps.at(2 * l).value().view(), ps.at(2 * l + 1).value().as_slice().unwrap()))
            .collect(),
        skips: &[],
    };
    let cot = PointsLoss { ns: es.nrows() as f32, ne: ee.nrows() as f32 };
    let out = fused::step(&mlp, es.view(), ee.view(), &cot, grads);
    let loss = out.grad.rows().into_iter().map(|r| (r.dot(&r).sqrt() - 1.0).abs()).sum::<f32>();
    drop(mlp);
    for (p, g) in ps.iter_mut().zip(grads.iter()) {
        p.grad_mut().assign(g);
    }
    adam.step(ps);
    loss
}

fn bench(c: &mut Criterion) {
    let mut rng = Rng(0x5EED);
    let mut ps = model(&mut rng);
    let mut adam = Adam::new(1e-4);
    let surface = rng.array((BATCH, 3), -1.0, 1.0);
    let random = rng.array((BATCH, 3), -4.0, 4.0);
    let features = |x: &Array2<f32>| {
        let tape = Tape::<f32>::new();
        tape.no_grad(|| encode(&tape.constant(x.clone())).value().clone())
    };
    let (es, ee) = (features(&surface), features(&random));
    let mut grads: Vec<Array2<f32>> = ps.iter().map(|p| Array2::zeros(p.value().dim())).collect();
    let widths: Vec<usize> = ps.iter().step_by(2).map(|p| p.value().nrows() * p.value().ncols()).collect();
    let flops = 7 * BATCH * 2 * widths.iter().sum::<usize>();
    let mut group = c.benchmark_group("fused");
    group.sample_size(20);
    group.throughput(Throughput::Elements(flops as u64));
    group.bench_function("mlp_step_4096", |b| {
        b.iter(|| black_box(fused_step(&mut ps, &mut adam, &es, &ee, &mut grads)))
    });
    group.bench_function("tape_step_4096", |b| b.iter(|| black_box(step(&mut ps, &mut adam, &surface, &random))));
    group.finish();

    let n = 131072;
    let x = rng.array((n, 3), -4.0, 4.0);
    let mut group = c.benchmark_group("mlp");
    group.sample_size(10);
    group.throughput(Throughput::Elements(n as u64));
    let mut out = Array2::<f32>::zeros((n, 1));
    // The MLP alone (the encoding is computed once, outside the timed loop): 6 x 128 ReLU, 1 output.
    let features = {
        let tape = Tape::<f32>::new();
        tape.no_grad(|| encode(&tape.constant(x.clone()))).value().to_owned()
    };
    let layers: Vec<Dense> = (0..=LAYERS)
        .map(|l| Dense {
            weight: ps.at(2 * l).value().view(),
            bias: ps.at(2 * l + 1).value().as_slice().unwrap(),
            relu: l < LAYERS,
        })
        .collect();
    group.bench_function("forward_131072", |b| {
        b.iter(|| {
            fused::forward(features.view(), &layers, out.view_mut());
            black_box(out[[0, 0]])
        })
    });
    group.bench_function("forward_131072_tape", |b| {
        b.iter(|| {
            let tape = Tape::new();
            let w = ps.leaves(&tape);
            tape.no_grad(|| {
                let mut h = tape.constant(features.clone());
                for l in 0..=LAYERS {
                    h = h.linear(&w[2 * l], &w[2 * l + 1], l < LAYERS);
                }
                black_box(h.value().sum())
            })
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
