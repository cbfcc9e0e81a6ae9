//! One training step of a ReLU MLP under a loss on its values and its input gradients, scheduled by hand.
//!
//! With masks `m_l = [z_l > 0]`, the gradient of `d` with respect to the features, seeded with
//! 1 per row, is `u_{n-1} = 1`, `u_{l-1} = (u_l W_l^T)[hidden] * m_{l-1}`, and `dd/dE` collects
//! `u_l W_l^T` at layer 0 and the feature columns of every skip layer. Since `relu'' = 0` that
//! backward pass is *linear* in the weights with the masks fixed, so reversing it again (the
//! cotangent `C` of `dd/dE`) runs *forward*: with `G_0 = C`, `v_l = (G_l W_l) * m_l` and
//! `G_l = [v_{l-1}, C]` at skip layers (`v_{l-1}` otherwise), and each layer's weight gradient
//! gains `G_l^T u_l`; the biases gain nothing (the masks are constant). The first-order term
//! through `d` (cotangent `s` per row) has deltas `s u_l`, so for a gradient row both terms are
//! one product, `dW_l += (s x_l + G_l)^T u_l`, with `x_l` the layer's input. Value rows take
//! an ordinary backward pass (the MLP op's, [`super::layers`]). In GEMM passes per layer: gradient rows forward, `u`, `v`, `dW`
//! (4); value rows forward, deltas, `dW` (3).
//!
//! Rows are split over the cores in parts ([`super::parts`]). Each part runs
//! [`TRAIN_CHUNK_ROWS`](super::TRAIN_CHUNK_ROWS) rows at a time
//! through the *whole* step: forward, input gradient, the caller's cotangents for those rows
//! ([`RowCotangents`]), and both backward terms, summing weight gradients into its own
//! partials, added up at the end. So every activation the backward pass reads is still in L2
//! (saving a whole step's activations instead streams ~40 MB through memory per step, which
//! measured 15-20% slower, more when other processes load the memory bus). That needs a loss
//! whose cotangent for a row depends on that row alone, as the SPEC losses (means of per-row
//! terms) do. The buffers are recycled between steps, so a step faults in no fresh pages.

use super::elementwise::{add_scaled_rows, copy, outer_masked, view, view_mut, weighted_colsum};
use super::layers::{Passes, Weights, backward_rows, forward_rows};
use super::net::{Plan, ReluMlp};
use super::parts::{Acts, Scratch, Workspace, chunks, partition, run, split_rows, split_slice, sum_partials};
use crate::gemm::{self, Epilogue, Kernel};
use ndarray::{Array2, ArrayView1, ArrayView2, ArrayViewMut2, s};
use std::ops::Range;

/// A loss's cotangents, asked for a chunk of rows at a time as soon as the step has computed
/// those rows' values (and, for gradient rows, their input gradients). Called from the worker
/// threads, in no fixed order; each call must overwrite every entry of its outputs (they
/// arrive zeroed).
pub trait RowCotangents: Sync {
    /// `dL/dd` for value rows `rows` (indices into the step's value set), whose values
    /// are `d`.
    fn value_rows(&self, rows: Range<usize>, d: &[f32], cot_d: &mut [f32]);

    /// `dL/dd` and `dL/d(dd/dE)` (`rows.len() x F`) for gradient rows `rows`, whose values
    /// are `d` and gradients with respect to the features `grad`.
    fn gradient_rows(
        &self,
        rows: Range<usize>,
        d: &[f32],
        grad: ArrayView2<'_, f32>,
        cot_d: &mut [f32],
        cot_grad: ArrayViewMut2<'_, f32>,
    );
}

/// What a step computes on its way to the gradients.
pub struct StepOutput {
    /// `d` for each value row.
    pub d_value: Vec<f32>,
    /// `d` for each gradient row.
    pub d_gradient: Vec<f32>,
    /// `N_g x F`: `dd/dE` for each gradient row.
    pub grad: Array2<f32>,
}

/// One training step: values `d` of the value rows, values and `dd/dE` of the gradient
/// rows, the loss's cotangents for them from `cot`, and `dL/dW_l`, `dL/db_l` written into
/// `grads` (order w0, b0, w1, b1, ...; shapes of the weights, biases `1 x out`), overwriting.
/// Equals what the generic tape gives for the same loss (reverse-over-reverse) up to f32
/// summation order. Uses the process's GEMM kernel ([`gemm::kernel`]).
///
/// # Panics
/// If the network's shapes do not chain (see [`ReluMlp`]), the two sets differ in width, or a
/// gradient is misshapen.
pub fn step(
    mlp: &ReluMlp<'_>,
    value_rows: ArrayView2<'_, f32>,
    gradient_rows: ArrayView2<'_, f32>,
    cot: &impl RowCotangents,
    grads: &mut [Array2<f32>],
) -> StepOutput {
    step_with(gemm::kernel(), mlp, value_rows, gradient_rows, cot, grads)
}

/// [`step`] on a chosen GEMM kernel (to compare kernels in one process).
///
/// # Panics
/// As [`step`], and if the CPU cannot run `kernel`.
pub fn step_with(
    kernel: Kernel,
    mlp: &ReluMlp<'_>,
    value_rows: ArrayView2<'_, f32>,
    gradient_rows: ArrayView2<'_, f32>,
    cot: &impl RowCotangents,
    grads: &mut [Array2<f32>],
) -> StepOutput {
    let plan = Plan::new(mlp, value_rows.ncols());
    let nl = plan.layers();
    assert_eq!(grads.len(), 2 * nl, "one weight and one bias gradient per layer");
    for l in 0..nl {
        assert_eq!(grads[2 * l].dim(), (plan.ins[l], plan.outs[l]), "layer {l}: weight gradient shape");
        assert_eq!(grads[2 * l + 1].dim(), (1, plan.outs[l]), "layer {l}: bias gradient shape");
    }
    let (out, workspaces) = run_parts(kernel, &plan, mlp, value_rows, gradient_rows, Some(cot as &dyn RowCotangents));
    sum_partials(&plan, &workspaces, grads);
    Workspace::recycle(workspaces);
    out
}

/// Distances and `dd/dE` (`N x F`) of every row of `features`: the step's first half, with
/// no loss (shading normals, slope estimates).
///
/// # Panics
/// If the network's shapes do not chain (see [`ReluMlp`]).
pub fn gradients(mlp: &ReluMlp<'_>, features: ArrayView2<'_, f32>) -> (Vec<f32>, Array2<f32>) {
    gradients_with(gemm::kernel(), mlp, features)
}

/// [`gradients`] on a chosen GEMM kernel.
///
/// # Panics
/// As [`gradients`], and if the CPU cannot run `kernel`.
pub fn gradients_with(kernel: Kernel, mlp: &ReluMlp<'_>, features: ArrayView2<'_, f32>) -> (Vec<f32>, Array2<f32>) {
    let plan = Plan::new(mlp, features.ncols());
    let none = features.slice(s![0..0, ..]);
    let (out, workspaces) = run_parts(kernel, &plan, mlp, none, features, None);
    Workspace::recycle(workspaces);
    (out.d_gradient, out.grad)
}

/// Runs every part (the backward terms too when there is a loss); returns the outputs and the
/// parts' workspaces with their gradient partials.
fn run_parts(
    kernel: Kernel,
    plan: &Plan,
    mlp: &ReluMlp<'_>,
    value_rows: ArrayView2<'_, f32>,
    gradient_rows: ArrayView2<'_, f32>,
    cot: Option<&dyn RowCotangents>,
) -> (StepOutput, Vec<Workspace>) {
    let f = plan.features;
    assert!(kernel.available(), "the {kernel} kernel needs an instruction set this CPU lacks");
    assert_eq!(gradient_rows.ncols(), f, "value and gradient rows differ in width");
    assert_eq!(plan.outputs(), 1, "the training step's network has one output");
    let (ns, ne) = (value_rows.nrows(), gradient_rows.nrows());
    let wts = Weights::new(kernel, plan, mlp, Passes::Backward);
    let ranges = partition(ns, ne);
    let mut workspaces = Workspace::take(ranges.len(), plan, true);
    let mut d_value = vec![0.0; ns];
    let mut d_gradient = vec![0.0; ne];
    let mut grad = Array2::zeros((ne, f));
    {
        let ds = split_slice(&mut d_value, ranges.iter().map(|r| r.0.len()));
        let de = split_slice(&mut d_gradient, ranges.iter().map(|r| r.1.len()));
        let ge = split_rows(grad.view_mut(), ranges.iter().map(|r| r.1.len()));
        let jobs: Vec<_> = workspaces.iter_mut().zip(&ranges).zip(ds).zip(de).zip(ge).collect();
        run(jobs, |((((ws, (rs, re)), ds), de), ge)| {
            let xs = value_rows.slice(s![rs.clone(), ..]);
            let xe = gradient_rows.slice(s![re.clone(), ..]);
            let io = PartIo { xs, xe, first_value: rs.start, first_gradient: re.start, ds, de, ge };
            run_part(kernel, plan, mlp, &wts, ws, io, cot);
        });
    }
    (StepOutput { d_value, d_gradient, grad }, workspaces)
}

/// A part's rows and where its outputs go.
struct PartIo<'a> {
    xs: ArrayView2<'a, f32>,
    xe: ArrayView2<'a, f32>,
    /// Index of `xs`'s first row in the step's value set.
    first_value: usize,
    /// Index of `xe`'s first row in the step's gradient set.
    first_gradient: usize,
    ds: &'a mut [f32],
    de: &'a mut [f32],
    ge: ArrayViewMut2<'a, f32>,
}

/// The part's rows, chunk by chunk, through the forward pass and, given a loss, the backward.
fn run_part(
    kernel: Kernel,
    plan: &Plan,
    mlp: &ReluMlp<'_>,
    wts: &Weights,
    ws: &mut Workspace,
    io: PartIo<'_>,
    cot: Option<&dyn RowCotangents>,
) {
    let PartIo { xs, xe, first_value, first_gradient, ds, de, mut ge } = io;
    let Workspace { acts, sc } = ws;
    let f = plan.features;
    for c in chunks(xs.nrows()) {
        let n = c.len();
        copy(view_mut(&mut acts.x, f, 0..n, f), xs.slice(s![c.clone(), ..]));
        forward_rows(kernel, plan, mlp, wts, acts, n, Some(column(&mut ds[c.clone()])));
        if let Some(cot) = cot {
            // The ordinary backward pass, its cotangent out of the scratch it borrows.
            let mut s = std::mem::take(&mut sc.s);
            s[..n].fill(0.0);
            cot.value_rows(first_value + c.start..first_value + c.end, &ds[c], &mut s[..n]);
            backward_rows(kernel, plan, wts, acts, sc, n, view(&s, 1, 0..n, 1), true, None);
            sc.s = s;
        }
    }
    for c in chunks(xe.nrows()) {
        let n = c.len();
        copy(view_mut(&mut acts.x, f, 0..n, f), xe.slice(s![c.clone(), ..]));
        forward_rows(kernel, plan, mlp, wts, acts, n, Some(column(&mut de[c.clone()])));
        input_grad_rows(kernel, plan, wts, acts, n, ge.slice_mut(s![c.clone(), ..]));
        if let Some(cot) = cot {
            let s = &mut sc.s[..n];
            s.fill(0.0);
            let mut cg = view_mut(&mut sc.cg, f, 0..n, f);
            cg.fill(0.0);
            let rows = first_gradient + c.start..first_gradient + c.end;
            cot.gradient_rows(rows, &de[c.clone()], ge.slice(s![c, ..]), s, cg);
            gradient_backward(kernel, plan, wts, acts, sc, n);
        }
    }
    if cot.is_some() {
        sc.finish();
    }
}

/// `d` as the `n x 1` output of the network's last layer.
fn column(d: &mut [f32]) -> ArrayViewMut2<'_, f32> {
    ArrayViewMut2::from_shape((d.len(), 1), d).expect("one column")
}

/// `u_l` of every hidden layer for the chunk's first `n` rows (into `acts.u`), and `dd/dE`
/// into `ge`.
fn input_grad_rows(
    kernel: Kernel,
    plan: &Plan,
    wts: &Weights,
    acts: &mut Acts,
    n: usize,
    mut ge: ArrayViewMut2<'_, f32>,
) {
    let nl = plan.layers();
    let wl = &wts.last;
    if nl == 1 {
        ge.rows_mut().into_iter().for_each(|mut r| r.assign(&ArrayView1::from(&wl[..])));
        return;
    }
    let Acts { h, u, .. } = acts;
    let top = nl - 2;
    let ht = plan.outs[top];
    let m = view(&h[top], plan.stride(top), 0..n, ht);
    outer_masked(kernel, view_mut(&mut u[top], ht, 0..n, ht), &wl[..ht], m);
    if plan.skip[nl - 1] {
        ge.rows_mut().into_iter().for_each(|mut r| r.assign(&ArrayView1::from(&wl[ht..])));
    } else {
        ge.fill(0.0);
    }
    let add = Epilogue { accumulate: true, ..Epilogue::default() };
    for l in (0..nl - 1).rev() {
        let (lower, upper) = u.split_at_mut(l);
        let ul = view(&upper[0], plan.outs[l], 0..n, plan.outs[l]);
        if let Some(feat) = &wts.feat[l] {
            kernel.rows_packed(ul, feat, ge.view_mut(), add);
        }
        if let Some(back) = &wts.back[l] {
            let hp = plan.outs[l - 1];
            let m = view(&h[l - 1], plan.stride(l - 1), 0..n, hp);
            let epi = Epilogue { mask: Some(m), ..Epilogue::default() };
            kernel.rows_packed(ul, back, view_mut(&mut lower[l - 1], hp, 0..n, hp), epi);
        }
    }
}

/// Both backward terms of the chunk's first `n` (gradient) rows, cotangents `sc.s` and
/// `sc.cg`: `C` carried forward through the masked layers, and `dW_l += (s x_l + G_l)^T u_l`.
fn gradient_backward(kernel: Kernel, plan: &Plan, wts: &Weights, acts: &Acts, sc: &mut Scratch, n: usize) {
    let Scratch { ping, pong, s, cg, gw, gb, fresh } = sc;
    let (nl, f) = (plan.layers(), plan.features);
    let (s, cg) = (&s[..n], view(cg, f, 0..n, f));
    copy(view_mut(ping, f, 0..n, f), cg);
    for l in 0..nl {
        let gin = plan.ins[l];
        if l + 1 < nl {
            let (o, st) = (plan.outs[l], plan.stride(l));
            let epi = Epilogue { mask: Some(view(&acts.h[l], st, 0..n, o)), ..Epilogue::default() };
            kernel.rows_packed(view(ping, gin, 0..n, gin), wts.hidden(l), view_mut(pong, st, 0..n, o), epi);
            if plan.skip[l + 1] {
                copy(view_mut(pong, st, 0..n, st).slice_move(s![.., o..]), cg);
            }
        }
        add_scaled_rows(kernel, view_mut(ping, gin, 0..n, gin), s, acts.input(plan, l, n));
        let p = view(ping, gin, 0..n, gin);
        if l + 1 < nl {
            let o = plan.outs[l];
            let ul = view(&acts.u[l], o, 0..n, o);
            kernel.at_b(
                p,
                ul,
                view_mut(&mut gw[l], o, 0..gin, o),
                Epilogue { accumulate: !fresh[l], ..Epilogue::default() },
            );
            fresh[l] = false;
            weighted_colsum(kernel, &mut gb[l], ul, Some(s));
        } else {
            weighted_colsum(kernel, &mut gw[l], p, None);
            gb[l][0] += s.iter().sum::<f32>();
        }
        std::mem::swap(ping, pong);
    }
}
