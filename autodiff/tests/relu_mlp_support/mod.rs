//! Shared by `relu_mlp.rs` (every SIMD kernel) and `relu_mlp_portable.rs` (`NSR_GEMM=portable`):
//! the MLP op ([`relu_mlp_fused`], on a chosen kernel) against the op-by-op tape network
//! ([`relu_mlp_ops`], on the process's kernel): values, `dx` and every weight and bias
//! gradient of `<g, y>` for a random cotangent `g`.
//!
//! Why the masks agree: both paths compute every hidden pre-activation as the same sum in the
//! same order (the tape's `linear` and the op's row product on the same kernel, or on two SIMD
//! kernels, which give the same bits; `tests/gemm.rs`), so the ReLU masks are equal and only
//! the last layer's values (dot products against a GEMM when narrow) and the backward sums
//! differ, in their order of summation.
//!
//! Tolerance, entry by entry. Every differing result is a sum whose terms both paths compute
//! from bitwise equal activations and masks: `y = x_L W_L + b` (`k_L + 1` terms), `delta_l`
//! (products of `g` through the layers above: `k_above` terms deep), `dW_l = x_l^T delta_l` and
//! `db_l` (N rows of those), `dx` (one product per layer that reads the features). With `M` the
//! same computation on absolute values (`A_L = |g|`, `A_{l-1} = (A_l |W_l|^T)[hidden] m_{l-1}`,
//! `M(dW_l) = |x_l|^T A_l`, `M(db_l) = colsum A_l`, `M(dx) = sum_l (A_l |W_l|^T)[features]`,
//! `M(y) = |x_L| |W_L| + |b_L|`) and `m` the depth of the sum, each path's rounding error is at
//! most `gamma_m M` (Higham, Accuracy and Stability, 3.1 and 3.5; any order, with or without
//! FMA) and, for rounding errors that behave as independent random variables, at most
//! `lambda sqrt(m) u M` with probability `1 - 2 exp(-lambda^2 / 2)` (Higham and Mary 2019,
//! Theorem 3.1; u = 2^-24). With lambda = 8 that fails once in ~10^14 entries, so the two paths
//! must agree within `2 lambda sqrt(m) u M` (about `6e-5 M` for the largest m here, N = 3000),
//! while a row dropped at a chunk or part boundary moves a weight gradient by `M / N` (3e-4 M)
//! and a wrong term (a skip's columns, a bias, a mask, a transpose) by O(M).

use ndarray::{Array2, Axis, s};
use nsr_autodiff::gemm::Kernel;
use nsr_autodiff::ops::{relu_mlp_fused, relu_mlp_ops};
use nsr_autodiff::{Tape, Var, concat, grad_with_seeds};

#[path = "../common/mod.rs"]
mod common;
pub use common::{Rng, kernels_like_tape};

/// A network as the tests hold it: `w0, b0, w1, b1, ...` and the skip layers.
pub struct Net {
    pub params: Vec<Array2<f32>>,
    pub skips: Vec<usize>,
    pub features: usize,
}

impl Net {
    /// `features -> hidden[0] -> ... -> outputs`, He-uniform weights, small biases.
    pub fn new(rng: &mut Rng, features: usize, hidden: &[usize], outputs: usize, skips: &[usize]) -> Net {
        let mut outs = hidden.to_vec();
        outs.push(outputs);
        let mut params = Vec::new();
        for (l, &out) in outs.iter().enumerate() {
            let fan_in = if l == 0 { features } else { outs[l - 1] + if skips.contains(&l) { features } else { 0 } };
            let bound = (6.0 / fan_in as f32).sqrt();
            params.push(rng.array((fan_in, out), -bound, bound));
            params.push(rng.array((1, out), -0.1, 0.1));
        }
        Net { params, skips: skips.to_vec(), features }
    }

    pub fn layers(&self) -> usize {
        self.params.len() / 2
    }
}

/// Each layer's input `x_l` and output `h_l` (values only), op by op as the tape runs it.
fn activations(net: &Net, x: &Array2<f32>) -> Vec<(Array2<f32>, Array2<f32>)> {
    let tape = Tape::new();
    let p: Vec<Var<f32>> = net.params.iter().map(|a| tape.constant(a.clone())).collect();
    let xv = tape.constant(x.clone());
    let n = net.layers();
    let mut h = xv.clone();
    let mut out = Vec::new();
    for l in 0..n {
        let input = if net.skips.contains(&l) { concat(&[&h, &xv], 1) } else { h };
        h = input.linear(&p[2 * l], &p[2 * l + 1], l + 1 < n);
        out.push((input.value().clone(), h.value().clone()));
    }
    out
}

/// The magnitudes `M` and sum depths `m` of the module comment: for `y`, `dx`, then `dW_l`,
/// `db_l` of each layer.
fn magnitudes(net: &Net, x: &Array2<f32>, g: &Array2<f32>) -> Vec<(Array2<f64>, usize)> {
    let acts = activations(net, x);
    let abs = |a: &Array2<f32>| a.mapv(|v| f64::from(v.abs()));
    let n = net.layers();
    let (rows, f) = x.dim();
    let ks: Vec<usize> = (0..n).map(|l| net.params[2 * l].nrows()).collect();
    let top_in = &acts[n - 1].0;
    let my = abs(top_in).dot(&abs(&net.params[2 * n - 2])) + abs(&net.params[2 * n - 1]);
    let mut out = vec![(my, ks[n - 1] + 1), (Array2::zeros((rows, f)), ks.iter().sum::<usize>())];
    let mut params = Vec::new();
    let mut a = abs(g);
    for l in (0..n).rev() {
        let above: usize = ks[l + 1..].iter().sum();
        params.push((abs(&acts[l].0).t().dot(&a), rows + above));
        params.push((a.sum_axis(Axis(0)).insert_axis(Axis(0)), rows + above));
        let back = a.dot(&abs(&net.params[2 * l]).t());
        let hidden = if l == 0 { 0 } else { acts[l - 1].1.ncols() };
        if l == 0 || net.skips.contains(&l) {
            out[1].0 += &back.slice(s![.., hidden..]);
        }
        if l > 0 {
            let mask = acts[l - 1].1.mapv(|v| if v > 0.0 { 1.0 } else { 0.0 });
            a = back.slice(s![.., ..hidden]).to_owned() * mask;
        }
    }
    // Collected top layer first, weight before bias: reverse the pairs.
    let mut pairs: Vec<_> = params.chunks(2).rev().flat_map(|p| p.to_vec()).collect();
    out.append(&mut pairs);
    out
}

/// `max |a - b| / (sqrt(m) u M)` over the entries (0 when empty): the error in units of the
/// probabilistic bound's scale.
fn scaled_error(a: &Array2<f32>, b: &Array2<f32>, mag: &Array2<f64>, m: usize) -> f64 {
    assert_eq!(a.dim(), b.dim(), "shapes differ");
    let unit = (m.max(1) as f64).sqrt() * f64::from(f32::EPSILON) / 2.0;
    a.iter().zip(b).zip(mag).fold(0.0f64, |e, ((&a, &b), &mag)| {
        let d = (f64::from(a) - f64::from(b)).abs();
        // An exact zero magnitude means both paths sum only zeros: they must agree exactly.
        e.max(if mag > 0.0 {
            d / (unit * mag)
        } else if d > 0.0 {
            f64::INFINITY
        } else {
            0.0
        })
    })
}

/// `2 lambda` with lambda = 8: the bound on `scaled_error` (module comment).
pub const BOUND: f64 = 16.0;

/// The op on `kernel` against the op-by-op tape for `rows` random inputs and a random
/// cotangent; `track_x` asks for `dx` too (else `x` is a constant). Returns the worst
/// [`scaled_error`], after checking the op records one node and its gradients have the
/// inputs' shapes.
pub fn compare(kernel: Kernel, net: &Net, rows: usize, track_x: bool, rng: &mut Rng) -> f64 {
    let x = rng.array((rows, net.features), -1.0, 1.0);
    let outs = net.params[net.params.len() - 1].ncols();
    let g = rng.array((rows, outs), -1.0, 1.0);
    let run = |fused: bool| {
        let tape = Tape::new();
        let xv = if track_x { tape.var(x.clone()) } else { tape.constant(x.clone()) };
        let p: Vec<Var<f32>> = net.params.iter().map(|a| tape.var(a.clone())).collect();
        let before = tape.len();
        let y = if fused { relu_mlp_fused(kernel, &xv, &p, &net.skips) } else { relu_mlp_ops(&xv, &p, &net.skips) };
        if fused {
            assert_eq!(tape.len(), before + 1, "the op records one node");
        }
        let wrt: Vec<&Var<f32>> = std::iter::once(&xv).chain(&p).collect();
        let grads = grad_with_seeds(&[&y], vec![g.clone()], &wrt, false).unwrap();
        let mut all = vec![y.value().clone()];
        all.extend(grads.iter().map(|v| v.value().clone()));
        all
    };
    let (got, want) = (run(true), run(false));
    let mags = magnitudes(net, &x, &g);
    let mut worst = 0.0f64;
    for (i, ((a, b), (mag, m))) in got.iter().zip(&want).zip(&mags).enumerate() {
        if i == 1 && !track_x {
            assert!(a.iter().all(|&v| v == 0.0), "dx of a constant input is zero");
            continue;
        }
        assert!(a.iter().all(|v| v.is_finite()), "result {i}: non-finite entries");
        worst = worst.max(scaled_error(a, b, mag, *m));
    }
    worst
}

/// The cases: output widths 1, 3 and 129 (a narrow last layer by dot products, a wide one past
/// two 64-wide panels), without skips, with a hidden skip and with a skip into the last layer,
/// hidden widths that straddle the kernels' 6- and 12-row tiles and 16-, 32- and 64-wide panels,
/// a single layer; rows around the 128-row chunk, and 3000 (several parts). The op runs on
/// `kernel`; `x` is tracked on every other row count.
pub fn run_all(kernel: Kernel) {
    let mut rng = Rng::new(7);
    let f = 11;
    let shapes: [(&[usize], &[usize]); 4] =
        [(&[37, 45, 33], &[]), (&[37, 45, 33], &[2]), (&[29, 31], &[1, 2]), (&[], &[])];
    for outputs in [1, 3, 129] {
        for (hidden, skips) in shapes {
            let net = Net::new(&mut rng, f, hidden, outputs, skips);
            for (i, rows) in [0, 1, 5, 127, 128, 129, 3000].into_iter().enumerate() {
                let track_x = i % 2 == 0;
                let err = compare(kernel, &net, rows, track_x, &mut rng);
                let what =
                    format!("{kernel}: hidden {hidden:?} -> {outputs}, skips {skips:?}, {rows} rows, dx {track_x}");
                eprintln!("{what}: error {err:.3} x sqrt(m) u M");
                assert!(err <= BOUND, "{what}: error {err} x sqrt(m) u M > {BOUND}");
            }
        }
    }
}
