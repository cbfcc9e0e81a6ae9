//! A ReLU MLP of any output width, forward and first-order backward (a vector-Jacobian
//! product), on the GEMM kernels: the two passes of the tape op [`crate::relu_mlp`].
//!
//! Both split rows over the cores in parts and run each part [`super::TRAIN_CHUNK_ROWS`] rows at a
//! time as the training step does ([`super::parts`], [`super::layers`]). The backward pass
//! **recomputes** each chunk's hidden activations from its input rows instead of keeping the
//! forward's: one more pass of the hidden layers (about a third more arithmetic) against
//! writing every activation to memory in the forward and reading it back (6 x 128 floats a row:
//! 400 MB for 131072 rows), faulting in that many fresh pages, and holding it on the tape until
//! the backward runs. Recomputed, a chunk's activations are still in L2 when its backward pass
//! reads them (the measurements that decided it are in `benches/relu_mlp.rs`). The
//! recomputation gives the forward's activations bit for bit (each element is one sum in one
//! order whatever the chunking), so the backward's ReLU masks are the forward's.

use super::elementwise::{copy, view_mut};
use super::layers::{Passes, Weights, backward_rows, forward_rows};
use super::net::{Plan, ReluMlp};
use super::parts::{Workspace, chunks, partition, run, split_rows, sum_partials};
use crate::gemm::{self, Kernel};
use ndarray::{Array2, ArrayView2, ArrayViewMut2, s};

/// `y = MLP(x)` (`N x out`) for features `x` (`N x F`), on `kernel`: the hidden layers by the
/// row product (bias and ReLU in its epilogue), the last by the row product or, when it is
/// narrow ([`crate::gemm::NARROW`] outputs or fewer), by dot products.
///
/// # Panics
/// If the network's shapes do not chain (see [`ReluMlp`]), `x` has the wrong width, or the CPU
/// cannot run `kernel`.
pub fn values(kernel: Kernel, mlp: &ReluMlp<'_>, x: ArrayView2<'_, f32>) -> Array2<f32> {
    assert!(kernel.available(), "the {kernel} kernel needs an instruction set this CPU lacks");
    let plan = Plan::new(mlp, x.ncols());
    let wts = Weights::new(kernel, &plan, mlp, Passes::Forward);
    let f = plan.features;
    let ranges: Vec<_> = partition(x.nrows(), 0).into_iter().map(|(r, _)| r).collect();
    let mut workspaces = Workspace::take(ranges.len(), &plan, false);
    let shape = (x.nrows(), plan.outputs());
    // SAFETY: the last layer's product (k > 0: a layer has inputs) stores every row of y.
    let y = unsafe {
        gemm::fresh(shape, kernel.writes_every_element(), |y| {
            let ys = split_rows(y, ranges.iter().map(|r| r.len()));
            run(workspaces.iter_mut().zip(&ranges).zip(ys).collect(), |((ws, rows), mut y)| {
                let x = x.slice(s![rows.clone(), ..]);
                for c in chunks(rows.len()) {
                    let n = c.len();
                    copy(view_mut(&mut ws.acts.x, f, 0..n, f), x.slice(s![c.clone(), ..]));
                    forward_rows(kernel, &plan, mlp, &wts, &mut ws.acts, n, Some(y.slice_mut(s![c, ..])));
                }
            })
        })
    };
    Workspace::recycle(workspaces);
    y
}

/// What [`vjp`] computes.
pub struct Cotangents {
    /// `dL/dx` (`N x F`), when asked for.
    pub x: Option<Array2<f32>>,
    /// `dL/dW_l`, `dL/db_l` in the order w0, b0, w1, b1, ... (shapes of the weights, biases
    /// `1 x out`), when asked for; else empty.
    pub params: Vec<Array2<f32>>,
}

/// The MLP's backward pass for output cotangent `g` (`N x out`) at features `x` (`N x F`), on
/// `kernel`: `dL/dx` if `want_x`, every weight and bias gradient if `want_params`. Chunk by chunk,
/// the hidden activations are recomputed from `x`, then `delta = g` runs down the layers
/// (`dW_l = x_l^T delta_l`, `db_l = colsum(delta_l)`, `delta_{l-1} = (delta_l W_l^T) [h_{l-1} >
/// 0]`, the feature columns of layer 0 and of every skip layer into `dx`). Each part sums its
/// rows' weight gradients into partials of its own, added up in the parts' order at the end:
/// the same inputs and thread count give the same bits.
///
/// # Panics
/// As [`values`], and if `g` is not `N x out`.
pub fn vjp(
    kernel: Kernel,
    mlp: &ReluMlp<'_>,
    x: ArrayView2<'_, f32>,
    g: ArrayView2<'_, f32>,
    want_x: bool,
    want_params: bool,
) -> Cotangents {
    assert!(kernel.available(), "the {kernel} kernel needs an instruction set this CPU lacks");
    let plan = Plan::new(mlp, x.ncols());
    let (m, f) = (x.nrows(), plan.features);
    assert_eq!(g.dim(), (m, plan.outputs()), "output cotangent shape");
    let g = g.as_standard_layout();
    let wts = Weights::new(kernel, &plan, mlp, Passes::Backward);
    let ranges: Vec<_> = partition(m, 0).into_iter().map(|(r, _)| r).collect();
    let mut workspaces = Workspace::take(ranges.len(), &plan, false);
    let mut backward = |dx: Option<ArrayViewMut2<'_, f32>>| {
        let dxs: Vec<_> = match dx {
            Some(dx) => split_rows(dx, ranges.iter().map(|r| r.len())).into_iter().map(Some).collect(),
            None => ranges.iter().map(|_| None).collect(),
        };
        run(workspaces.iter_mut().zip(&ranges).zip(dxs).collect(), |((ws, rows), mut dx)| {
            let (x, g) = (x.slice(s![rows.clone(), ..]), g.slice(s![rows.clone(), ..]));
            let Workspace { acts, sc } = ws;
            for c in chunks(rows.len()) {
                let n = c.len();
                copy(view_mut(&mut acts.x, f, 0..n, f), x.slice(s![c.clone(), ..]));
                forward_rows(kernel, &plan, mlp, &wts, acts, n, None);
                let dx = dx.as_mut().map(|dx| dx.slice_mut(s![c.clone(), ..]));
                backward_rows(kernel, &plan, &wts, acts, sc, n, g.slice(s![c, ..]), want_params, dx);
            }
            sc.finish();
        });
    };
    let dx = if want_x {
        // SAFETY: layer 0's product (k = out > 0) stores every row of dx (backward_rows).
        Some(unsafe { gemm::fresh((m, f), kernel.writes_every_element(), |dx| backward(Some(dx))) })
    } else {
        backward(None);
        None
    };
    let mut params = Vec::new();
    if want_params {
        params = (0..plan.layers())
            .flat_map(|l| [Array2::zeros((plan.ins[l], plan.outs[l])), Array2::zeros((1, plan.outs[l]))])
            .collect();
        sum_partials(&plan, &workspaces, &mut params);
    }
    Workspace::recycle(workspaces);
    Cotangents { x: dx, params }
}
