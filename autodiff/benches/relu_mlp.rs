//! The ReLU MLP as one tape op ([`nsr_autodiff::relu_mlp`]) against the same network op by op
//! on the tape ([`relu_mlp_ops`]), on image training's two networks (SPEC `volsdf`): the trunk
//! 39 -> 6 x 128 -> 129 (a harmonic encoding in, the geometry and a 128-wide feature out) and the
//! colour head 128 -> 2 x 128 -> 3, at 32768 and 131072 rows.
//!
//! - `BATCH/NET/forward_{op,tape}`: a fresh tape, the parameters as leaves, the network recorded;
//! - `BATCH/NET/forward_backward_{op,tape}`: the same, then the gradients of `<g, y>` for a fixed
//!   cotangent `g` with respect to every parameter (and to the input, for the colour head, whose
//!   input is the trunk's feature); the seed's copy (`N x out` floats) is in both, the input is
//!   shared, not copied;
//! - `BATCH/NET/forward_dense_stack`: [`fused::forward`] (inference, no tape), the yardstick
//!   for the op's forward and backward: three of them is the nominal work of a training pass.
//!
//! Throughput is nominal FLOPs, `2 N sum(in out)` per forward and three times that for a forward
//! and backward (what the tape computes; the op's recomputation of the hidden layers is not
//! counted), so criterion's "elem/s" reads as FLOP/s. The runs of one shape and pass alternate:
//! each benchmark times its own member of a round (the op, the tape and, for the forward, the
//! dense stack, one after another), so a slow spell of a shared host hits all of them alike;
//! compare their medians (`target/criterion/relu_mlp/.../new/estimates.json`) as ratios.
//!
//! `cargo bench -p nsr-autodiff --bench relu_mlp` (`-- 32768/` for one batch size)

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use ndarray::Array2;
use nsr_autodiff::ops::relu_mlp_ops;
use nsr_autodiff::{Tape, Var, fused, grad_with_seeds, relu_mlp};
use std::cell::RefCell;
use std::hint::black_box;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// A small deterministic generator (xorshift) so the bench needs no extra crates.
struct Rng(u64);
impl Rng {
    fn array(&mut self, shape: (usize, usize), lo: f32, hi: f32) -> Array2<f32> {
        Array2::from_shape_simple_fn(shape, || {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
        })
    }
}

/// A network's name, parameters (`w0, b0, ...`, He-uniform) and whether its input is tracked.
struct Net {
    name: &'static str,
    params: Vec<Array2<f32>>,
    track_input: bool,
}

impl Net {
    fn new(rng: &mut Rng, name: &'static str, widths: &[usize], track_input: bool) -> Net {
        let params = widths
            .windows(2)
            .flat_map(|w| {
                let bound = (6.0 / w[0] as f32).sqrt();
                [rng.array((w[0], w[1]), -bound, bound), rng.array((1, w[1]), -0.1, 0.1)]
            })
            .collect();
        Net { name, params, track_input }
    }

    fn macs(&self) -> usize {
        self.params.iter().step_by(2).map(|w| w.len()).sum()
    }
}

type MlpFn = fn(&Var<f32>, &[Var<f32>], &[usize]) -> Var<f32>;

/// The network recorded on a fresh tape, then (with a seed) its backward pass.
/// The input is a leaf sharing `x` (no copy), asked for only when the network's input is tracked.
fn pass(mlp: MlpFn, net: &Net, x: &Rc<Array2<f32>>, seed: Option<&Array2<f32>>) -> f32 {
    let tape = Tape::new();
    let xv = tape.var_shared(Rc::clone(x));
    let p: Vec<Var<f32>> = net.params.iter().map(|w| tape.var(w.clone())).collect();
    let y = mlp(&xv, &p, &[]);
    let Some(seed) = seed else { return y.value()[[0, 0]] };
    let wrt: Vec<&Var<f32>> = net.track_input.then_some(&xv).into_iter().chain(&p).collect();
    let grads = grad_with_seeds(&[&y], vec![seed.clone()], &wrt, false).unwrap();
    grads[0].value()[[0, 0]]
}

/// Times each of `runs` in turn, `iters` rounds, and returns the total of run `own`: every
/// member of a round is measured under the same load, so a slow spell of a shared host hits
/// them alike and their ratio holds.
fn alternated(iters: u64, own: usize, runs: &[&dyn Fn()]) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        for (i, run) in runs.iter().enumerate() {
            let start = Instant::now();
            run();
            if i == own {
                total += start.elapsed();
            }
        }
    }
    total
}

fn bench(c: &mut Criterion) {
    let mut rng = Rng(0x5EED);
    let nets = [
        Net::new(&mut rng, "trunk", &[39, 128, 128, 128, 128, 128, 128, 129], false),
        Net::new(&mut rng, "colour", &[128, 128, 128, 3], true),
    ];
    let mut group = c.benchmark_group("relu_mlp");
    group.sampling_mode(SamplingMode::Flat).sample_size(10);
    group.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    for n in [32768usize, 131072] {
        for net in &nets {
            let x = Rc::new(rng.array((n, net.params[0].nrows()), -1.0, 1.0));
            let seed = rng.array((n, net.params[net.params.len() - 1].ncols()), -1.0, 1.0);
            let flops = 2 * n * net.macs();
            let id = |what: &str| BenchmarkId::new(format!("{n}/{}", net.name), what);
            let layers: Vec<fused::Dense> = net
                .params
                .chunks(2)
                .enumerate()
                .map(|(l, wb)| fused::Dense {
                    weight: wb[0].view(),
                    bias: wb[1].as_slice().unwrap(),
                    relu: 2 * l + 2 < net.params.len(),
                })
                .collect();
            let out = RefCell::new(Array2::zeros(seed.dim()));
            let dense = || {
                let mut out = out.borrow_mut();
                fused::forward(x.view(), &layers, out.view_mut());
                black_box(out[[0, 0]]);
            };
            let op = || _ = black_box(pass(relu_mlp, net, &x, None));
            let tape = || _ = black_box(pass(relu_mlp_ops, net, &x, None));
            group.throughput(Throughput::Elements(flops as u64));
            for (own, what) in ["forward_op", "forward_tape", "forward_dense_stack"].into_iter().enumerate() {
                group
                    .bench_function(id(what), |b| b.iter_custom(|iters| alternated(iters, own, &[&op, &tape, &dense])));
            }
            let op = || _ = black_box(pass(relu_mlp, net, &x, Some(&seed)));
            let tape = || _ = black_box(pass(relu_mlp_ops, net, &x, Some(&seed)));
            group.throughput(Throughput::Elements(3 * flops as u64));
            for (own, what) in ["forward_backward_op", "forward_backward_tape"].into_iter().enumerate() {
                group.bench_function(id(what), |b| b.iter_custom(|iters| alternated(iters, own, &[&op, &tape])));
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
