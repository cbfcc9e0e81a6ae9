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
//! an ordinary backward pass. In GEMM passes per layer: gradient rows forward, `u`, `v`, `dW`
//! (4); value rows forward, deltas, `dW` (3).
//!
//! Rows are split over the cores in parts. Each part runs [`TRAIN_CHUNK_ROWS`] rows at a time
//! through the *whole* step: forward, input gradient, the caller's cotangents for those rows
//! ([`RowCotangents`]), and both backward terms, summing weight gradients into its own
//! partials, added up at the end. So every activation the backward pass reads is still in L2
//! (saving a whole step's activations instead streams ~40 MB through memory per step, which
//! measured 15-20% slower, more when other processes load the memory bus). That needs a loss
//! whose cotangent for a row depends on that row alone, as the SPEC losses (means of per-row
//! terms) do. The buffers are recycled between steps, so a step faults in no fresh pages.

use super::elementwise::{add_scaled_rows, copy, matvec, outer_masked, view, view_mut, weighted_colsum};
use super::net::{Plan, ReluMlp};
use crate::ftz::FtzGuard;
use crate::gemm::{self, Epilogue, Kernel, Packed};
use ndarray::{Array2, ArrayView1, ArrayView2, ArrayViewMut2, Axis, s};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::{Mutex, MutexGuard};

/// Rows a part runs through the whole step at a time: a chunk's outputs and `u` of all layers
/// (768 KiB for 6 x 128), the packed weights (~0.7 MiB) and the gradient partials (~0.4 MiB)
/// together fit the 2 MiB L2. Measured against 256 rows (which spill): 2-5% faster.
pub const TRAIN_CHUNK_ROWS: usize = 128;

/// Fewest rows worth a part of their own (a rayon fork costs ~10 us, a 128-row chunk ~100 us).
const MIN_PART_ROWS: usize = 128;

/// Parts per worker thread: with one each, a step waits for whichever core was shared with
/// another process; more cost one more weight-gradient partial (~0.4 MB) each to add up.
const PARTS_PER_THREAD: usize = 2;

/// Workspaces kept for reuse (a few steps' worth on a many-core machine).
const POOL_MAX: usize = 64;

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

/// One part's chunk buffers and weight-gradient partials.
#[derive(Default)]
struct Workspace {
    acts: Acts,
    sc: Scratch,
}

/// A chunk's saved activations.
#[derive(Default)]
struct Acts {
    /// Features, `F` wide.
    x: Vec<f32>,
    /// Output of each hidden layer, row stride [`Plan::stride`] (features appended when the
    /// next layer is a skip).
    h: Vec<Vec<f32>>,
    /// `u_l` of each hidden layer (gradient-row chunks).
    u: Vec<Vec<f32>>,
}

#[derive(Default)]
struct Scratch {
    ping: Vec<f32>,
    pong: Vec<f32>,
    /// The chunk's cotangents of `d`.
    s: Vec<f32>,
    /// The chunk's cotangents of `dd/dE`, `F` wide.
    cg: Vec<f32>,
    /// `dW_l` partial, `in x out` row-major.
    gw: Vec<Vec<f32>>,
    /// Whether hidden layer `l`'s `gw` is still unwritten (its first product overwrites it,
    /// sparing a zero fill of every partial per step).
    fresh: Vec<bool>,
    /// `db_l` partial.
    gb: Vec<Vec<f32>>,
}

static POOL: Mutex<Vec<Workspace>> = Mutex::new(Vec::new());

/// Locks, ignoring poisoning: the buffers hold no invariant a panic could break.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Resizes without caring about the contents (every entry is written before it is read).
fn fit(v: &mut Vec<f32>, n: usize) {
    v.resize(n, 0.0);
}

impl Workspace {
    fn prepare(&mut self, plan: &Plan) {
        let (c, f, hidden) = (TRAIN_CHUNK_ROWS, plan.features, plan.layers() - 1);
        let Workspace { acts, sc } = self;
        fit(&mut acts.x, c * f);
        acts.h.resize_with(hidden, Vec::new);
        acts.u.resize_with(hidden, Vec::new);
        for l in 0..hidden {
            fit(&mut acts.h[l], c * plan.stride(l));
            fit(&mut acts.u[l], c * plan.outs[l]);
        }
        fit(&mut sc.ping, c * plan.widest());
        fit(&mut sc.pong, c * plan.widest());
        fit(&mut sc.s, c);
        fit(&mut sc.cg, c * f);
        sc.gw.resize_with(plan.layers(), Vec::new);
        sc.gb.resize_with(plan.layers(), Vec::new);
        let top = plan.layers() - 1;
        for l in 0..plan.layers() {
            fit(&mut sc.gw[l], plan.ins[l] * plan.outs[l]);
            fit(&mut sc.gb[l], plan.outs[l]);
            sc.gb[l].fill(0.0);
        }
        sc.gw[top].fill(0.0);
        sc.fresh.clear();
        sc.fresh.resize(top, true);
    }
}

impl Acts {
    /// Layer `l`'s input for the chunk's first `n` rows.
    fn input(&self, plan: &Plan, l: usize, n: usize) -> ArrayView2<'_, f32> {
        if l == 0 {
            view(&self.x, plan.features, 0..n, plan.features)
        } else {
            view(&self.h[l - 1], plan.ins[l], 0..n, plan.ins[l])
        }
    }
}

impl Scratch {
    /// Zeros the partials no row wrote (a part without rows of either set).
    fn finish(&mut self) {
        for (gw, fresh) in self.gw.iter_mut().zip(&self.fresh) {
            if *fresh {
                gw.fill(0.0);
            }
        }
    }
}

/// Weights in the forms the passes want, prepared once per call.
struct Weights {
    /// `W_l` of each hidden layer (forward and the `v` pass).
    w: Vec<Packed>,
    /// `W_l^T[.., hidden]` of each layer `l >= 1` (`u` and delta passes; `None` at 0).
    back: Vec<Option<Packed>>,
    /// `W_l^T[.., features]`: all of `W_0^T`, and the feature rows' part at skip layers.
    feat: Vec<Option<Packed>>,
    /// The output layer's weight column.
    last: Vec<f32>,
}

impl Weights {
    /// Packs every hidden layer's three forms, layers in parallel.
    fn new(kernel: Kernel, plan: &Plan, mlp: &ReluMlp<'_>) -> Weights {
        let nl = plan.layers();
        type Forms = (Packed, Option<Packed>, Option<Packed>);
        let forms: Vec<Forms> = (0..nl - 1)
            .into_par_iter()
            .map(|l| {
                let w = mlp.layers[l].0;
                let hp = if l == 0 { 0 } else { plan.outs[l - 1] };
                let back = (l > 0).then(|| kernel.pack(w.t().slice(s![.., ..hp])));
                let feat = (l == 0 || plan.skip[l]).then(|| kernel.pack(w.t().slice(s![.., hp..])));
                (kernel.pack(w), back, feat)
            })
            .collect();
        let (mut w, mut back, mut feat) = (Vec::new(), Vec::new(), Vec::new());
        for (a, b, c) in forms {
            w.push(a);
            back.push(b);
            feat.push(c);
        }
        let last = mlp.layers[nl - 1].0.column(0).to_vec();
        Weights { w, back, feat, last }
    }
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
    grads.par_chunks_exact_mut(2).enumerate().for_each(|(l, pair)| {
        let [gw, gb] = pair else { unreachable!("chunks of two") };
        sum_into(gw, workspaces.iter().map(|ws| &ws.sc.gw[l][..]));
        sum_into(gb, workspaces.iter().map(|ws| &ws.sc.gb[l][..]));
    });
    recycle(workspaces);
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
    recycle(workspaces);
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
    let (ns, ne) = (value_rows.nrows(), gradient_rows.nrows());
    let wts = Weights::new(kernel, plan, mlp);
    let ranges = partition(ns, ne);
    let mut workspaces: Vec<Workspace> = {
        let mut pool = lock(&POOL);
        ranges.iter().map(|_| pool.pop().unwrap_or_default()).collect()
    };
    workspaces.iter_mut().for_each(|ws| ws.prepare(plan));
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

/// `out = sum of parts` (row-major partials), in the parts' order (so a step's gradients do
/// not depend on timing).
fn sum_into<'a>(out: &mut Array2<f32>, mut parts: impl Iterator<Item = &'a [f32]>) {
    let Some(out) = out.as_slice_mut() else {
        // Not row-major (a caller's transposed array): sum row-major, then assign.
        let mut sum = Array2::zeros(out.raw_dim());
        sum_into(&mut sum, parts);
        out.assign(&sum);
        return;
    };
    match parts.next() {
        Some(first) => out.copy_from_slice(first),
        None => out.fill(0.0),
    }
    for p in parts {
        out.iter_mut().zip(p).for_each(|(o, &v)| *o += v);
    }
}

fn recycle(workspaces: Vec<Workspace>) {
    let mut pool = lock(&POOL);
    for ws in workspaces {
        if pool.len() < POOL_MAX {
            pool.push(ws);
        }
    }
}

/// Value and gradient row ranges of each part: both sets split evenly, so every part does
/// the same mix of work, into [`PARTS_PER_THREAD`] parts per worker so that rayon can
/// rebalance when a core is busy with something else.
fn partition(ns: usize, ne: usize) -> Vec<(Range<usize>, Range<usize>)> {
    let threads = rayon::current_num_threads().max(1);
    let parts = (PARTS_PER_THREAD * threads).min((ns + ne).div_ceil(MIN_PART_ROWS)).max(1);
    let (cs, ce) = (ns.div_ceil(parts), ne.div_ceil(parts));
    (0..parts).map(|p| ((p * cs).min(ns)..((p + 1) * cs).min(ns), (p * ce).min(ne)..((p + 1) * ce).min(ne))).collect()
}

fn split_slice(mut rest: &mut [f32], lens: impl Iterator<Item = usize>) -> Vec<&mut [f32]> {
    lens.map(|n| {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(n);
        rest = tail;
        head
    })
    .collect()
}

fn split_rows<'a>(rest: ArrayViewMut2<'a, f32>, lens: impl Iterator<Item = usize>) -> Vec<ArrayViewMut2<'a, f32>> {
    let mut rest = Some(rest);
    lens.map(|n| {
        let (head, tail) = rest.take().expect("one view per part").split_at(Axis(0), n);
        rest = Some(tail);
        head
    })
    .collect()
}

/// Runs each job on its own rayon task (inline when there is one), denormals flushed.
fn run<J: Send>(jobs: Vec<J>, f: impl Fn(J) + Sync + Send) {
    if jobs.len() == 1 {
        let _g = FtzGuard::new();
        jobs.into_iter().for_each(f);
    } else {
        jobs.into_par_iter().for_each(|j| {
            let _g = FtzGuard::new();
            f(j)
        });
    }
}

/// `0..n` in chunks of [`TRAIN_CHUNK_ROWS`].
fn chunks(n: usize) -> impl Iterator<Item = Range<usize>> {
    (0..n).step_by(TRAIN_CHUNK_ROWS).map(move |a| a..(a + TRAIN_CHUNK_ROWS).min(n))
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
        forward_rows(kernel, plan, mlp, wts, acts, n, &mut ds[c.clone()]);
        if let Some(cot) = cot {
            let s = &mut sc.s[..n];
            s.fill(0.0);
            cot.value_rows(first_value + c.start..first_value + c.end, &ds[c], s);
            value_backward(kernel, plan, wts, acts, sc, n);
        }
    }
    for c in chunks(xe.nrows()) {
        let n = c.len();
        copy(view_mut(&mut acts.x, f, 0..n, f), xe.slice(s![c.clone(), ..]));
        forward_rows(kernel, plan, mlp, wts, acts, n, &mut de[c.clone()]);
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

/// The chunk's first `n` rows through every layer: hidden outputs into `acts.h`, distances
/// into `d`.
#[allow(clippy::too_many_arguments)]
fn forward_rows(
    kernel: Kernel,
    plan: &Plan,
    mlp: &ReluMlp<'_>,
    wts: &Weights,
    acts: &mut Acts,
    n: usize,
    d: &mut [f32],
) {
    let (nl, f) = (plan.layers(), plan.features);
    let Acts { x, h, .. } = acts;
    for (l, &(_, b)) in mlp.layers.iter().enumerate() {
        let (done, rest) = h.split_at_mut(l);
        let a = if l == 0 { view(x, f, 0..n, f) } else { view(&done[l - 1], plan.ins[l], 0..n, plan.ins[l]) };
        if l + 1 < nl {
            let (out, st) = (&mut rest[0], plan.stride(l));
            let epi = Epilogue { bias: Some(b), relu: true, ..Epilogue::default() };
            kernel.rows_packed(a, &wts.w[l], view_mut(out, st, 0..n, plan.outs[l]), epi);
            if plan.skip[l + 1] {
                let dst = view_mut(out, st, 0..n, st);
                copy(dst.slice_move(s![.., plan.outs[l]..]), view(x, f, 0..n, f));
            }
        } else {
            matvec(kernel, d, a, &wts.last, b[0]);
        }
    }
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
    outer_masked(kernel, view_mut(&mut u[top], ht, 0..n, ht), None, &wl[..ht], m);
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

/// Ordinary backward pass of the chunk's first `n` (value) rows, cotangents `sc.s`.
fn value_backward(kernel: Kernel, plan: &Plan, wts: &Weights, acts: &Acts, sc: &mut Scratch, n: usize) {
    let Scratch { ping, pong, s, gw, gb, fresh, .. } = sc;
    let s = &s[..n];
    let nl = plan.layers();
    let top = nl - 1;
    weighted_colsum(kernel, &mut gw[top], acts.input(plan, top, n), Some(s));
    gb[top][0] += s.iter().sum::<f32>();
    if nl == 1 {
        return;
    }
    let ht = plan.outs[nl - 2];
    let m = view(&acts.h[nl - 2], plan.stride(nl - 2), 0..n, ht);
    outer_masked(kernel, view_mut(ping, ht, 0..n, ht), Some(s), &wts.last[..ht], m);
    for l in (0..nl - 1).rev() {
        let (o, i) = (plan.outs[l], plan.ins[l]);
        let delta = view(ping, o, 0..n, o);
        kernel.at_b(
            acts.input(plan, l, n),
            delta,
            view_mut(&mut gw[l], o, 0..i, o),
            Epilogue { accumulate: !fresh[l], ..Epilogue::default() },
        );
        fresh[l] = false;
        weighted_colsum(kernel, &mut gb[l], delta, None);
        if let Some(back) = &wts.back[l] {
            let hp = plan.outs[l - 1];
            let m = view(&acts.h[l - 1], plan.stride(l - 1), 0..n, hp);
            let epi = Epilogue { mask: Some(m), ..Epilogue::default() };
            kernel.rows_packed(delta, back, view_mut(pong, hp, 0..n, hp), epi);
            std::mem::swap(ping, pong);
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
            kernel.rows_packed(view(ping, gin, 0..n, gin), &wts.w[l], view_mut(pong, st, 0..n, o), epi);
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
