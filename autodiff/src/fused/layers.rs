//! A chunk of rows through a ReLU MLP and back, on the GEMM kernels: the passes the training
//! step ([`super::step`]) and the MLP op's schedules ([`super::values`], [`super::vjp()`]) share,
//! and the weights in the forms they want.

use super::elementwise::{copy, view, view_mut, weighted_colsum};
use super::net::{Plan, ReluMlp};
use super::parts::{Acts, Scratch};
use crate::gemm::{Epilogue, Kernel, Packed};
use ndarray::{ArrayView2, ArrayViewMut2, s};
use rayon::prelude::*;

/// Weights in the forms the passes want, prepared once per call.
pub(super) struct Weights {
    /// `W_l` packed for the row product: every hidden layer, and for a forward pass the last
    /// unless it is narrow ([`Plan::transposed_top`]; `None` then).
    pub w: Vec<Option<Packed>>,
    /// `W_l^T[.., hidden]` of each layer `l >= 1` for a backward pass (`u` and delta passes;
    /// `None` at 0).
    pub back: Vec<Option<Packed>>,
    /// `W_l^T[.., features]` for a backward pass: all of `W_0^T`, and the feature rows' part at
    /// skip layers.
    pub feat: Vec<Option<Packed>>,
    /// The last layer's `W^T` (`out x in`, row-major): the narrow forward's dot products; for
    /// one output, the weight column.
    pub last: Vec<f32>,
}

/// Which passes a call runs, so [`Weights::new`] packs only their forms.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Passes {
    /// The forward pass through every layer ([`super::values`]).
    Forward,
    /// The hidden layers forward, then backward (the training step, [`super::vjp()`]); a
    /// narrow last layer forward too.
    Backward,
}

impl Weights {
    /// Packs every layer's forms for `passes`, layers in parallel.
    pub fn new(kernel: Kernel, plan: &Plan, mlp: &ReluMlp<'_>, passes: Passes) -> Weights {
        let nl = plan.layers();
        let backward = passes == Passes::Backward;
        type Forms = (Option<Packed>, Option<Packed>, Option<Packed>);
        let forms: Vec<Forms> = (0..nl)
            .into_par_iter()
            .map(|l| {
                let w = mlp.layers[l].0;
                let hp = if l == 0 { 0 } else { plan.outs[l - 1] };
                let forward = l + 1 < nl || !(backward || plan.transposed_top());
                let back = (backward && l > 0).then(|| kernel.pack(w.t().slice(s![.., ..hp])));
                let feat = (backward && (l == 0 || plan.skip[l])).then(|| kernel.pack(w.t().slice(s![.., hp..])));
                (forward.then(|| kernel.pack(w)), back, feat)
            })
            .collect();
        let (mut w, mut back, mut feat) = (Vec::new(), Vec::new(), Vec::new());
        for (a, b, c) in forms {
            w.push(a);
            back.push(b);
            feat.push(c);
        }
        let last = mlp.layers[nl - 1].0.t().iter().copied().collect();
        Weights { w, back, feat, last }
    }

    /// Hidden layer `l`'s packed `W_l`.
    pub fn hidden(&self, l: usize) -> &Packed {
        self.w[l].as_ref().expect("hidden layers are packed")
    }

    /// The last layer's `W^T` as `out x in`.
    pub fn last_t(&self, plan: &Plan) -> ArrayView2<'_, f32> {
        let top = plan.layers() - 1;
        ArrayView2::from_shape((plan.outs[top], plan.ins[top]), &self.last).expect("out x in floats")
    }
}

/// The chunk's first `n` rows (features in `acts.x`) through every hidden layer into `acts.h`
/// (the skip layers' inputs completed with the features), then, given `out` (`n x out`), the
/// last layer into it: by dot products when it is narrow ([`Kernel::rows_dot`]), else the row
/// product. Each hidden output element is the same sum in the same order as the tape's `linear`
/// on the same kernel computes, whatever the chunking (the kernels sum over k in one order).
pub(super) fn forward_rows(
    kernel: Kernel,
    plan: &Plan,
    mlp: &ReluMlp<'_>,
    wts: &Weights,
    acts: &mut Acts,
    n: usize,
    mut out: Option<ArrayViewMut2<'_, f32>>,
) {
    let (nl, f) = (plan.layers(), plan.features);
    let Acts { x, h, .. } = acts;
    for (l, &(_, b)) in mlp.layers.iter().enumerate() {
        let (done, rest) = h.split_at_mut(l);
        let a = if l == 0 { view(x, f, 0..n, f) } else { view(&done[l - 1], plan.ins[l], 0..n, plan.ins[l]) };
        let epi = Epilogue { bias: Some(b), relu: l + 1 < nl, ..Epilogue::default() };
        if l + 1 < nl {
            let (o, st) = (&mut rest[0], plan.stride(l));
            kernel.rows_packed(a, wts.hidden(l), view_mut(o, st, 0..n, plan.outs[l]), epi);
            if plan.skip[l + 1] {
                let dst = view_mut(o, st, 0..n, st);
                copy(dst.slice_move(s![.., plan.outs[l]..]), view(x, f, 0..n, f));
            }
        } else if let Some(out) = out.as_mut() {
            match &wts.w[l] {
                Some(w) => kernel.rows_packed(a, w, out.view_mut(), epi),
                None if plan.transposed_top() => kernel.rows_dot(a, wts.last_t(plan), out.view_mut(), epi),
                None => panic!("a wide last layer forward needs the forward pass's weights"),
            }
        }
    }
}

/// The ordinary backward pass of the chunk's first `n` rows, whose forward pass `acts` holds
/// ([`forward_rows`]), given the cotangent `g` (`n x out`) of the outputs: with `params`, the
/// weight and bias gradients added to the partials in `sc`; given `dx` (`n x F`), the features'
/// cotangent written into it (overwriting; its contents may be anything). With `delta_L = g` and masks `m_l = [h_l > 0]`: `dW_l += x_l^T
/// delta_l`, `db_l += colsum(delta_l)`, `delta_{l-1} = (delta_l W_l^T)[.., hidden] * m_{l-1}`,
/// and `dx += (delta_l W_l^T)[.., features]` at layer 0 and every skip layer. A narrow last
/// layer's weight gradient is kept transposed (`g^T x_L`: a product `n` rows deep and `out`
/// rows tall, not `out` columns wide).
#[allow(clippy::too_many_arguments)]
pub(super) fn backward_rows(
    kernel: Kernel,
    plan: &Plan,
    wts: &Weights,
    acts: &Acts,
    sc: &mut Scratch,
    n: usize,
    g: ArrayView2<'_, f32>,
    params: bool,
    mut dx: Option<ArrayViewMut2<'_, f32>>,
) {
    let Scratch { ping, pong, gw, gb, fresh, .. } = sc;
    let top = plan.layers() - 1;
    let add = Epilogue { accumulate: true, ..Epilogue::default() };
    let mut dx_written = false;
    for l in (0..=top).rev() {
        let (i, o) = (plan.ins[l], plan.outs[l]);
        let delta = if l == top { g.view() } else { view(ping, o, 0..n, o) };
        if params {
            let x = acts.input(plan, l, n);
            if l < top {
                let epi = Epilogue { accumulate: !fresh[l], ..Epilogue::default() };
                kernel.at_b(x, delta, view_mut(&mut gw[l], o, 0..i, o), epi);
                fresh[l] = false;
            } else if let (1, Some(s)) = (o, delta.as_slice()) {
                // One output: a weighted column sum (the same floats as the 1 x in transpose).
                weighted_colsum(kernel, &mut gw[l], x, Some(s));
            } else if plan.transposed_top() {
                kernel.at_b(delta, x, view_mut(&mut gw[l], i, 0..o, i), add);
            } else {
                kernel.at_b(x, delta, view_mut(&mut gw[l], o, 0..i, o), add);
            }
            weighted_colsum(kernel, &mut gb[l], delta, None);
        }
        if let (Some(dx), Some(feat)) = (dx.as_mut(), &wts.feat[l]) {
            // The first (highest) layer that reads the features overwrites: dx need not be
            // cleared, nor read from memory once more (layer 0 always writes it).
            let epi = Epilogue { accumulate: dx_written, ..Epilogue::default() };
            kernel.rows_packed(delta, feat, dx.view_mut(), epi);
            dx_written = true;
        }
        if let Some(back) = &wts.back[l] {
            let hp = plan.outs[l - 1];
            let m = view(&acts.h[l - 1], plan.stride(l - 1), 0..n, hp);
            let epi = Epilogue { mask: Some(m), ..Epilogue::default() };
            kernel.rows_packed(delta, back, view_mut(pong, hp, 0..n, hp), epi);
            std::mem::swap(ping, pong);
        }
    }
}
