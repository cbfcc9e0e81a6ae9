//! One optimisation step of the point-cloud fit, two ways that give the same gradients:
//! - [`tape_step`]: the losses on the generic tape, reverse over reverse (any activation, the reference);
//! - [`fused_step`]: ReLU networks through the hand-scheduled `nsr_autodiff::fused::train` pass, with the
//!   encoding's Jacobian and the losses' cotangents written out here (what W2 measures).
//!
//! Both leave the gradients in the parameters' `grad` and return the loss terms; the caller steps the optimiser.

use super::losses::{LossWeights, Losses, eikonal_term, inter_term, losses_var, normal_term, sign};
use crate::model::{Activation, Harmonic, NetworkConfig, SdfNetwork, forward_var};
use nsr_autodiff::fused::{RowCotangents, step};
use nsr_autodiff::ndarray::{Array2, ArrayView1, ArrayView2, ArrayViewMut2, Axis, concatenate, s};
use nsr_autodiff::{ParamSet, Real, Tape, Var, grad};
use std::ops::Range;

/// One batch: cloud points (with normals when the normal term is on) and random points in the bounds.
pub struct Batch<'a, T = f32> {
    /// Cloud points, `N x 3`.
    pub surface: ArrayView2<'a, T>,
    /// Their unit normals, `N x 3`, when the normal term is on.
    pub normals: Option<ArrayView2<'a, T>>,
    /// Random points in the bounds, `M x 3`.
    pub random: ArrayView2<'a, T>,
}

/// Whether [`fused_step`] can train this network.
pub fn fused_applies(net: &SdfNetwork) -> bool {
    net.config.activation == Activation::Relu
}

/// The SPEC losses of `batch` on a tape, for the network `config` with weights `w` (leaves of that tape): the
/// total to differentiate and the terms. This is what [`tape_step`] runs, generic over the float so the f64
/// gradient checks run it too.
pub fn loss_var<T: Real>(
    config: &NetworkConfig,
    w: &[Var<T>],
    batch: &Batch<'_, T>,
    weights: &LossWeights,
) -> (Var<T>, Losses) {
    let tape = w[0].tape();
    let xs = tape.var(batch.surface.to_owned());
    let d_s = forward_var(config, w, &xs);
    let xr = tape.var(batch.random.to_owned());
    let d_r = forward_var(config, w, &xr);
    let [g_r] = grad(&[&d_r.sum()], &[&xr], true).expect("x is on the tape").try_into().expect("one input");
    let normal_fit = match batch.normals {
        Some(n) if weights.normal > 0.0 => {
            let [g_s] = grad(&[&d_s.sum()], &[&xs], true).expect("x is on the tape").try_into().expect("one input");
            Some((g_s, tape.constant(n.to_owned())))
        }
        _ => None,
    };
    losses_var(weights, &d_s, &d_r, &g_r, normal_fit.as_ref().map(|(g, n)| (g, n)))
}

/// The losses and their gradients on the generic tape.
pub fn tape_step(net: &mut SdfNetwork, batch: &Batch<'_>, weights: &LossWeights) -> Losses {
    let tape = Tape::new();
    let w = net.params.leaves(&tape);
    let (total, terms) = loss_var(&net.config, &w, batch, weights);
    let grads = grad(&[&total], &w.iter().collect::<Vec<_>>(), false).expect("weights are on the tape");
    drop(w);
    net.params.zero_grad();
    net.params.accumulate(&grads);
    terms
}

/// The same losses and gradients by the fused pass (ReLU networks only; see [`fused_applies`]).
///
/// # Panics
/// If the network's activation is not ReLU.
pub fn fused_step(net: &mut SdfNetwork, batch: &Batch<'_>, weights: &LossWeights) -> Losses {
    assert!(fused_applies(net), "the fused step trains ReLU networks");
    let enc = net.config.encoding();
    let normals = batch.normals.filter(|_| weights.normal > 0.0);
    let (n_s, n_r) = (batch.surface.nrows(), batch.random.nrows());
    // Cloud points need an input gradient only for the normal term; then they join the random points' pass.
    let (plain, with_grad) = match normals {
        Some(_) => (
            batch.surface.slice_move(s![0..0, ..]),
            concatenate(Axis(0), &[batch.surface, batch.random]).expect("both N x 3"),
        ),
        None => (batch.surface, batch.random.to_owned()),
    };
    let e_plain = enc.encode(plain);
    let e_grad = enc.encode(with_grad.view());
    let mut grads: Vec<Array2<f32>> = net.params.iter().map(|p| Array2::zeros(p.value().dim())).collect();
    let cot = PointsCotangents {
        enc: &enc,
        features: e_grad.view(),
        weights,
        n_s: n_s as f32,
        n_r: n_r as f32,
        normals: normals.map(|n| n.reborrow()),
    };
    let out = step(&net.relu_mlp(), e_plain.view(), e_grad.view(), &cot, &mut grads);
    for (p, g) in net.params.iter_mut().zip(grads) {
        *p.grad_mut() = g;
    }

    // The loss values, from the distances and gradients the step computed.
    let g = enc.pullback_encoded(e_grad.view(), out.grad.view());
    let cloud_rows = if normals.is_some() { n_s } else { 0 };
    let surface_d: &[f32] = if normals.is_some() { &out.d_gradient[..n_s] } else { &out.d_value };
    // A mean over no rows (a batch without cloud points, as image training's geometry terms) is 0.
    let mean = |sum: f64, n: usize| if n == 0 { 0.0 } else { (sum / n as f64) as f32 };
    let mut terms = Losses {
        surface: mean(surface_d.iter().map(|d| f64::from(d.abs())).sum(), n_s),
        inter: mean(out.d_gradient[cloud_rows..].iter().map(|&d| f64::from(inter_term(d).0)).sum(), n_r),
        eikonal: mean(g.outer_iter().skip(cloud_rows).map(|r| f64::from(eikonal_term(row3(r)).0)).sum(), n_r),
        normal: match normals {
            Some(n) => {
                let sum = g.outer_iter().zip(n.outer_iter()).map(|(g, n)| f64::from(normal_term(row3(g), row3(n)).0));
                mean(sum.sum(), n_s)
            }
            None => 0.0,
        },
        total: 0.0,
    };
    terms.total =
        terms.surface + weights.inter * terms.inter + weights.eikonal * terms.eikonal + weights.normal * terms.normal;
    terms
}

/// The SPEC losses' cotangents row by row, as the fused step asks for them.
struct PointsCotangents<'a> {
    enc: &'a Harmonic,
    /// Encoded rows of the gradient pass: the cloud first when the normal term is on, then the random points.
    features: ArrayView2<'a, f32>,
    weights: &'a LossWeights,
    n_s: f32,
    n_r: f32,
    /// The cloud's normals, when the normal term is on.
    normals: Option<ArrayView2<'a, f32>>,
}

impl RowCotangents for PointsCotangents<'_> {
    fn value_rows(&self, _rows: Range<usize>, d: &[f32], cot_d: &mut [f32]) {
        // d/dd mean |d| = sign(d) / N.
        for (c, &d) in cot_d.iter_mut().zip(d) {
            *c = sign(d) / self.n_s;
        }
    }

    fn gradient_rows(
        &self,
        rows: Range<usize>,
        d: &[f32],
        grad: ArrayView2<'_, f32>,
        cot_d: &mut [f32],
        mut cot_grad: ArrayViewMut2<'_, f32>,
    ) {
        let e = self.features.slice(s![rows.clone(), ..]);
        let g = self.enc.pullback_encoded(e, grad);
        let mut cot_g = Array2::<f32>::zeros((rows.len(), 3));
        let cloud_rows = self.normals.map_or(0, |n| n.nrows());
        for (i, r) in rows.enumerate() {
            let (cot, scale) = match self.normals {
                Some(n) if r < cloud_rows => {
                    cot_d[i] = sign(d[i]) / self.n_s;
                    (normal_term(row3(g.row(i)), row3(n.row(r))).1, self.weights.normal / self.n_s)
                }
                _ => {
                    cot_d[i] = self.weights.inter * inter_term(d[i]).1 / self.n_r;
                    (eikonal_term(row3(g.row(i))).1, self.weights.eikonal / self.n_r)
                }
            };
            for j in 0..3 {
                cot_g[[i, j]] = scale * cot[j];
            }
        }
        cot_grad.assign(&self.enc.pushforward_encoded(e, cot_g.view()));
    }
}

/// A row of three as an array.
fn row3(r: ArrayView1<'_, f32>) -> [f32; 3] {
    [r[0], r[1], r[2]]
}

/// One step of the course's sphere pretraining, `mean (d(p) - (|p| - 1))^2` on `points`; returns the loss.
pub fn pretrain_step(net: &mut SdfNetwork, points: ArrayView2<'_, f32>) -> f32 {
    let target: Vec<f32> = points.outer_iter().map(|p| p.dot(&p).sqrt() - 1.0).collect();
    let n = points.nrows() as f32;
    if fused_applies(net) {
        let e = net.config.encoding().encode(points);
        let none = e.slice(s![0..0, ..]);
        let mut grads: Vec<Array2<f32>> = net.params.iter().map(|p| Array2::zeros(p.value().dim())).collect();
        let out = step(&net.relu_mlp(), e.view(), none, &SphereTargets { target: &target, n }, &mut grads);
        for (p, g) in net.params.iter_mut().zip(grads) {
            *p.grad_mut() = g;
        }
        return out.d_value.iter().zip(&target).map(|(d, t)| (d - t) * (d - t)).sum::<f32>() / n;
    }
    let config = &net.config;
    fit_on_tape(&mut net.params, target, |tape, w| forward_var(config, w, &tape.constant(points.to_owned())))
}

/// `mean (d - t)^2` for the distances `distance` computes from the leaves of `params` on a fresh tape: its
/// gradient goes into `params`, the loss is returned. Every task's sphere pretraining on the tape is this.
pub fn fit_on_tape(
    params: &mut ParamSet<f32>,
    target: Vec<f32>,
    distance: impl FnOnce(&Tape<f32>, &[Var<f32>]) -> Var<f32>,
) -> f32 {
    let tape = Tape::new();
    let w = params.leaves(&tape);
    let d = distance(&tape, &w);
    let t = tape.constant(Array2::from_shape_vec((target.len(), 1), target).expect("N x 1"));
    let loss = d.sub(&t).square().mean();
    let grads = grad(&[&loss], &w.iter().collect::<Vec<_>>(), false).expect("weights are on the tape");
    drop(w);
    params.zero_grad();
    params.accumulate(&grads);
    loss.item()
}

/// Cotangents of the pretraining loss `mean (d - t)^2` (surface rows only).
struct SphereTargets<'a> {
    target: &'a [f32],
    n: f32,
}

impl RowCotangents for SphereTargets<'_> {
    fn value_rows(&self, rows: Range<usize>, d: &[f32], cot_d: &mut [f32]) {
        for ((c, &d), &t) in cot_d.iter_mut().zip(d).zip(&self.target[rows]) {
            *c = 2.0 * (d - t) / self.n;
        }
    }

    fn gradient_rows(
        &self,
        _: Range<usize>,
        _: &[f32],
        _: ArrayView2<'_, f32>,
        _: &mut [f32],
        _: ArrayViewMut2<'_, f32>,
    ) {
        unreachable!("pretraining has no gradient rows")
    }
}
