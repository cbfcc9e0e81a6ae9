//! One optimisation step of the point-cloud fit, two ways that give the same gradients:
//! - [`tape_step`]: the losses on the generic tape, reverse over reverse (any activation, the reference);
//! - [`fused_step`]: ReLU networks through the hand-scheduled `nsr_autodiff::fused::train` pass, with the
//!   encoding's Jacobian and the losses' cotangents written out here (what W2 measures).
//!
//! Both leave the gradients in the parameters' `grad` and return the loss terms; the caller steps the optimiser.

use super::losses::{INTER_SHARPNESS, LossWeights, Losses, losses_var, sign};
use crate::model::{Activation, SdfNetwork, forward_var};
use nsr_autodiff::fused::{ReluMlp, step_backward, step_forward};
use nsr_autodiff::ndarray::{Array2, ArrayView2, Axis, concatenate};
use nsr_autodiff::{Tape, grad};

/// One batch: cloud points (with normals when the normal term is on) and random points in the bounds.
pub struct Batch<'a> {
    /// Cloud points, `N x 3`.
    pub surface: ArrayView2<'a, f32>,
    /// Their unit normals, `N x 3`, when the normal term is on.
    pub normals: Option<ArrayView2<'a, f32>>,
    /// Random points in the bounds, `M x 3`.
    pub random: ArrayView2<'a, f32>,
}

/// Whether [`fused_step`] can train this network.
pub fn fused_applies(net: &SdfNetwork) -> bool {
    net.config.activation == Activation::Relu
}

/// The losses and their gradients on the generic tape.
pub fn tape_step(net: &mut SdfNetwork, batch: &Batch<'_>, weights: &LossWeights) -> Losses {
    let tape = Tape::new();
    let w = net.params.leaves(&tape);
    let cfg = &net.config;
    let xs = tape.var(batch.surface.to_owned());
    let d_s = forward_var(cfg, &w, &xs);
    let xr = tape.var(batch.random.to_owned());
    let d_r = forward_var(cfg, &w, &xr);
    let [g_r] = grad(&[&d_r.sum()], &[&xr], true).expect("x is on the tape").try_into().expect("one input");
    let normal_fit = match batch.normals {
        Some(n) if weights.normal > 0.0 => {
            let [g_s] = grad(&[&d_s.sum()], &[&xs], true).expect("x is on the tape").try_into().expect("one input");
            Some((g_s, tape.constant(n.to_owned())))
        }
        _ => None,
    };
    let (total, terms) = losses_var(weights, &d_s, &d_r, &g_r, normal_fit.as_ref().map(|(g, n)| (g, n)));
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
    let use_normals = weights.normal > 0.0 && batch.normals.is_some();
    let (n_s, n_r) = (batch.surface.nrows(), batch.random.nrows());
    // Cloud points need an input gradient only for the normal term; then they join the random points' pass.
    let (plain, with_grad) = if use_normals {
        (
            batch.surface.slice_move(nsr_autodiff::ndarray::s![0..0, ..]),
            concatenate(Axis(0), &[batch.surface, batch.random]).expect("both N x 3"),
        )
    } else {
        (batch.surface, batch.random.to_owned())
    };
    let e_plain = enc.encode(plain);
    let e_grad = enc.encode(with_grad.view());
    let mut grads: Vec<Array2<f32>> = net.params.iter().map(|p| Array2::zeros(p.value().dim())).collect();
    let mut terms = Losses::default();
    {
        let mlp = relu_mlp(net);
        let fwd = step_forward(&mlp, e_plain.view(), e_grad.view());
        let g = enc.pullback_encoded(e_grad.view(), fwd.grad_eikonal.view());
        let offset = if use_normals { n_s } else { 0 };

        // Surface term: d/dd mean |d| = sign(d) / N.
        let surface_d: &[f32] = if use_normals { &fwd.d_eikonal[..n_s] } else { &fwd.d_surface };
        terms.surface = surface_d.iter().map(|d| d.abs()).sum::<f32>() / n_s as f32;
        let cot_surface: Vec<f32> = surface_d.iter().map(|&d| sign(d) / n_s as f32).collect();

        let mut cot_d = vec![0.0f32; with_grad.nrows()];
        let mut cot_g = Array2::<f32>::zeros((with_grad.nrows(), 3));
        let (mut inter, mut eikonal, mut normal) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..n_r {
            let r = offset + i;
            let d = fwd.d_eikonal[r];
            let e = (-INTER_SHARPNESS * d.abs()).exp();
            inter += e as f64;
            cot_d[r] = weights.inter * -INTER_SHARPNESS * sign(d) * e / n_r as f32;
            let gi = [g[[r, 0]], g[[r, 1]], g[[r, 2]]];
            let len = (gi[0] * gi[0] + gi[1] * gi[1] + gi[2] * gi[2]).sqrt();
            eikonal += (len - 1.0).abs() as f64;
            if len > 0.0 {
                let s = weights.eikonal * sign(len - 1.0) / (len * n_r as f32);
                for j in 0..3 {
                    cot_g[[r, j]] = s * gi[j];
                }
            }
        }
        if use_normals {
            let nrm = batch.normals.expect("checked above");
            for i in 0..n_s {
                cot_d[i] = cot_surface[i];
                let diff = [g[[i, 0]] - nrm[[i, 0]], g[[i, 1]] - nrm[[i, 1]], g[[i, 2]] - nrm[[i, 2]]];
                let len = (diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2]).sqrt();
                normal += len as f64;
                if len > 0.0 {
                    for j in 0..3 {
                        cot_g[[i, j]] = weights.normal * diff[j] / (len * n_s as f32);
                    }
                }
            }
        }
        terms.inter = (inter / n_r as f64) as f32;
        terms.eikonal = (eikonal / n_r as f64) as f32;
        terms.normal = if use_normals { (normal / n_s as f64) as f32 } else { 0.0 };
        terms.total = terms.surface
            + weights.inter * terms.inter
            + weights.eikonal * terms.eikonal
            + weights.normal * terms.normal;
        let cot_e = enc.pushforward_encoded(e_grad.view(), cot_g.view());
        let cot_plain = if use_normals { Vec::new() } else { cot_surface };
        step_backward(&mlp, &fwd, &cot_plain, &cot_d, cot_e.view(), &mut grads);
    }
    for (p, g) in net.params.iter_mut().zip(grads) {
        *p.grad_mut() = g;
    }
    terms
}

/// The network's weights as the fused pass takes them.
fn relu_mlp(net: &SdfNetwork) -> ReluMlp<'_> {
    crate::model::relu_mlp(net.params.iter().map(|p| p.value()), &net.config.skips)
}

/// One step of the course's sphere pretraining, `mean (d(p) - (|p| - 1))^2` on `points`; returns the loss.
pub fn pretrain_step(net: &mut SdfNetwork, points: ArrayView2<'_, f32>) -> f32 {
    let target: Vec<f32> = points.outer_iter().map(|p| p.dot(&p).sqrt() - 1.0).collect();
    let n = points.nrows() as f32;
    if fused_applies(net) {
        let enc = net.config.encoding();
        let e = enc.encode(points);
        let none = Array2::<f32>::zeros((0, enc.width()));
        let mut grads: Vec<Array2<f32>> = net.params.iter().map(|p| Array2::zeros(p.value().dim())).collect();
        let loss = {
            let mlp = relu_mlp(net);
            let fwd = step_forward(&mlp, e.view(), none.view());
            let cot: Vec<f32> = fwd.d_surface.iter().zip(&target).map(|(d, t)| 2.0 * (d - t) / n).collect();
            step_backward(&mlp, &fwd, &cot, &[], none.view(), &mut grads);
            fwd.d_surface.iter().zip(&target).map(|(d, t)| (d - t) * (d - t)).sum::<f32>() / n
        };
        for (p, g) in net.params.iter_mut().zip(grads) {
            *p.grad_mut() = g;
        }
        return loss;
    }
    let tape = Tape::new();
    let w = net.params.leaves(&tape);
    let d = forward_var(&net.config, &w, &tape.constant(points.to_owned()));
    let t = tape.constant(Array2::from_shape_vec((target.len(), 1), target).expect("N x 1"));
    let loss = d.sub(&t).square().mean();
    let grads = grad(&[&loss], &w.iter().collect::<Vec<_>>(), false).expect("weights are on the tape");
    drop(w);
    net.params.zero_grad();
    net.params.accumulate(&grads);
    loss.item()
}
