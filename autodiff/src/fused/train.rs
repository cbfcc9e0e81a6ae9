//! One training step of a ReLU MLP under an input-gradient (eikonal) loss, scheduled by hand.
//!
//! With masks `m_l = [z_l > 0]`, the gradient of `d` with respect to the features, seeded with
//! 1 per row, is `u_{n-1} = 1`, `u_{l-1} = (u_l W_l^T)[hidden] * m_{l-1}`, and `dd/dE` collects
//! `u_l W_l^T` at layer 0 and the feature columns of every skip layer. Since `relu'' = 0` that
//! backward pass is *linear* in the weights with the masks fixed, so reversing it again (the
//! cotangent `C` of `dd/dE`) runs *forward*: with `G_0 = C`, `v_l = (G_l W_l) * m_l` and
//! `G_l = [v_{l-1}, C]` at skip layers (`v_{l-1}` otherwise), and each layer's weight gradient
//! gains `G_l^T u_l`; the biases gain nothing (the masks are constant). The first-order term
//! through `d` (cotangent `s` per row) has deltas `s u_l`, so for an eikonal row both terms are
//! one product, `dW_l += (s x_l + G_l)^T u_l`, with `x_l` the layer's input. Surface rows take
//! an ordinary backward pass. In GEMM passes per layer: eikonal rows forward, `u`, `v`, `dW`
//! (4); surface rows forward, deltas, `dW` (3).
//!
//! Rows are split over the cores in parts, each part runs [`TRAIN_CHUNK_ROWS`] rows at a time
//! through all layers (so one layer's output is still in L2 when the next reads it), keeps
//! every layer's output and `u` for the backward pass, and sums weight gradients into its own
//! partials, added up at the end. Those buffers are recycled between steps (a pool the
//! [`StepForward`] returns its parts to when dropped), so a step faults in no fresh pages.

use super::net::{Plan, ReluMlp};
use super::rows::{
    Epilogue, Operand, add_scaled_rows, at_b, copy, matvec, outer_masked, times, view, view_mut, weighted_colsum,
};
use crate::ftz::FtzGuard;
use crate::gemm::{self, Kernel};
use ndarray::{Array2, ArrayView1, ArrayView2, ArrayViewMut2, Axis, s};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::{Mutex, MutexGuard};

/// Rows one part runs through all layers at a time: a 256 x 128 f32 activation is 128 KiB, so
/// a chunk's outputs, `u` and masks of all layers (~1.5 MiB for 6 x 128) stay in the 2 MiB L2.
pub const TRAIN_CHUNK_ROWS: usize = 256;

/// Fewest rows worth a part of their own (a rayon fork costs ~10 us, a 128-row chunk ~100 us).
const MIN_PART_ROWS: usize = 128;

/// Parts per worker thread: with one each, a step waits for whichever core was shared with
/// another process; more cost one more weight-gradient partial (~0.4 MB) each to add up.
const PARTS_PER_THREAD: usize = 2;

/// Parts kept for reuse (a few steps' worth on a many-core machine).
const POOL_MAX: usize = 64;

/// What the forward pass produces, plus the saved activations [`step_backward`] needs.
pub struct StepForward {
    /// `d` for each surface row.
    pub d_surface: Vec<f32>,
    /// `d` for each eikonal row.
    pub d_eikonal: Vec<f32>,
    /// `N_e x F`: `dd/dE` for each eikonal row.
    pub grad_eikonal: Array2<f32>,
    saved: Saved,
}

/// Saved state; returns its buffers to the pool on drop (so `StepForward`'s public fields
/// may still be moved out).
struct Saved {
    plan: Plan,
    kernel: Kernel,
    /// The forward pass's weights, packed, reused by the backward pass.
    wts: Weights,
    parts: Vec<Part>,
}

impl Drop for Saved {
    fn drop(&mut self) {
        let mut pool = lock(&POOL);
        for p in self.parts.drain(..) {
            if pool.len() < POOL_MAX {
                pool.push(p);
            }
        }
    }
}

/// The rows one worker owns, with everything saved for them.
#[derive(Default)]
struct Part {
    /// Its surface rows (of the caller's arrays).
    surface: Range<usize>,
    /// Its eikonal rows.
    eikonal: Range<usize>,
    /// Features, surface rows then eikonal rows, `F` wide.
    x: Vec<f32>,
    /// Output of each hidden layer, same rows, row stride [`Plan::stride`] (features appended
    /// when the next layer is a skip).
    h: Vec<Vec<f32>>,
    /// `u_l` of each hidden layer, eikonal rows only.
    u: Vec<Vec<f32>>,
    /// Backward-pass buffers and weight-gradient partials.
    scratch: Mutex<Scratch>,
}

#[derive(Default)]
struct Scratch {
    ping: Vec<f32>,
    pong: Vec<f32>,
    /// `dW_l` partial, `in x out` row-major.
    gw: Vec<Vec<f32>>,
    /// Whether hidden layer `l`'s `gw` is still unwritten (its first product overwrites it,
    /// sparing a zero fill of every partial per step).
    fresh: Vec<bool>,
    /// `db_l` partial.
    gb: Vec<Vec<f32>>,
}

static POOL: Mutex<Vec<Part>> = Mutex::new(Vec::new());

/// Locks, ignoring poisoning: the buffers hold no invariant a panic could break.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Resizes without caring about the contents (every entry is written before it is read).
fn fit(v: &mut Vec<f32>, n: usize) {
    v.resize(n, 0.0);
}

impl Part {
    fn prepare(&mut self, plan: &Plan, surface: Range<usize>, eikonal: Range<usize>) {
        let (ns, ne) = (surface.len(), eikonal.len());
        let hidden = plan.layers() - 1;
        fit(&mut self.x, (ns + ne) * plan.features);
        self.h.resize_with(hidden, Vec::new);
        self.u.resize_with(hidden, Vec::new);
        for l in 0..hidden {
            fit(&mut self.h[l], (ns + ne) * plan.stride(l));
            fit(&mut self.u[l], ne * plan.outs[l]);
        }
        self.surface = surface;
        self.eikonal = eikonal;
    }

    /// Layer `l`'s input for `rows` (part-local, surface rows first).
    fn input(&self, plan: &Plan, l: usize, rows: Range<usize>) -> ArrayView2<'_, f32> {
        if l == 0 {
            view(&self.x, plan.features, rows, plan.features)
        } else {
            view(&self.h[l - 1], plan.ins[l], rows, plan.ins[l])
        }
    }
}

impl Scratch {
    fn prepare(&mut self, plan: &Plan) {
        let n = TRAIN_CHUNK_ROWS * plan.widest();
        fit(&mut self.ping, n);
        fit(&mut self.pong, n);
        self.gw.resize_with(plan.layers(), Vec::new);
        self.gb.resize_with(plan.layers(), Vec::new);
        let top = plan.layers() - 1;
        for l in 0..plan.layers() {
            fit(&mut self.gw[l], plan.ins[l] * plan.outs[l]);
            fit(&mut self.gb[l], plan.outs[l]);
            self.gb[l].fill(0.0);
        }
        self.gw[top].fill(0.0);
        self.fresh.clear();
        self.fresh.resize(top, true);
    }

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
    w: Vec<Operand>,
    /// `W_l^T[.., hidden]` of each layer `l >= 1` (`u` and delta passes; `None` at 0).
    back: Vec<Option<Operand>>,
    /// `W_l^T[.., features]`: all of `W_0^T`, and the feature rows' part at skip layers.
    feat: Vec<Option<Operand>>,
    /// The output layer's weight column.
    last: Vec<f32>,
}

impl Weights {
    /// Packs every hidden layer's three forms, layers in parallel.
    fn new(kernel: Kernel, plan: &Plan, mlp: &ReluMlp<'_>) -> Weights {
        let nl = plan.layers();
        type Forms = (Operand, Option<Operand>, Option<Operand>);
        let forms: Vec<Forms> = (0..nl - 1)
            .into_par_iter()
            .map(|l| {
                let w = mlp.layers[l].0;
                let hp = if l == 0 { 0 } else { plan.outs[l - 1] };
                let back = (l > 0).then(|| Operand::new(kernel, w.t().slice(s![.., ..hp])));
                let feat = (l == 0 || plan.skip[l]).then(|| Operand::new(kernel, w.t().slice(s![.., hp..])));
                (Operand::new(kernel, w), back, feat)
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

/// Forward for both point sets: surface rows get `d` only; eikonal rows get `d` and `dd/dE`.
/// Uses the process's GEMM kernel ([`gemm::kernel`]).
///
/// # Panics
/// If the network's shapes do not chain (see [`ReluMlp`]) or the two sets differ in width.
pub fn step_forward(mlp: &ReluMlp<'_>, surface: ArrayView2<'_, f32>, eikonal: ArrayView2<'_, f32>) -> StepForward {
    step_forward_with(gemm::kernel(), mlp, surface, eikonal)
}

/// [`step_forward`] on a chosen GEMM kernel (to compare the portable path with AVX-512);
/// [`step_backward`] uses the same one.
///
/// # Panics
/// As [`step_forward`], and if `kernel` is AVX-512 on a CPU without it.
pub fn step_forward_with(
    kernel: Kernel,
    mlp: &ReluMlp<'_>,
    surface: ArrayView2<'_, f32>,
    eikonal: ArrayView2<'_, f32>,
) -> StepForward {
    let f = surface.ncols();
    assert_eq!(eikonal.ncols(), f, "surface and eikonal rows differ in width");
    let plan = Plan::new(mlp, f);
    let (ns, ne) = (surface.nrows(), eikonal.nrows());
    let wts = Weights::new(kernel, &plan, mlp);
    let ranges = partition(ns, ne);
    let mut parts: Vec<Part> = {
        let mut pool = lock(&POOL);
        ranges.iter().map(|_| pool.pop().unwrap_or_default()).collect()
    };
    for (p, (rs, re)) in parts.iter_mut().zip(&ranges) {
        p.prepare(&plan, rs.clone(), re.clone());
    }
    let mut d_surface = vec![0.0; ns];
    let mut d_eikonal = vec![0.0; ne];
    let mut grad_eikonal = Array2::zeros((ne, f));
    {
        let ds = split_slice(&mut d_surface, ranges.iter().map(|r| r.0.len()));
        let de = split_slice(&mut d_eikonal, ranges.iter().map(|r| r.1.len()));
        let ge = split_rows(grad_eikonal.view_mut(), ranges.iter().map(|r| r.1.len()));
        let jobs: Vec<_> = parts.iter_mut().zip(ds).zip(de).zip(ge).collect();
        run(jobs, |(((part, ds), de), ge)| {
            let xs = surface.slice(s![part.surface.clone(), ..]);
            let xe = eikonal.slice(s![part.eikonal.clone(), ..]);
            forward_part(kernel, &plan, mlp, &wts, part, xs, xe, ds, de, ge);
        });
    }
    StepForward { d_surface, d_eikonal, grad_eikonal, saved: Saved { plan, kernel, wts, parts } }
}

/// Given cotangents `dL/dd_surface` (`N_s`), `dL/dd_eikonal` (`N_e`) and `dL/d(grad_eikonal)`
/// (`N_e x F`), writes `dL/dW_l` and `dL/db_l` into `grads` (order w0, b0, w1, b1, ...; shapes
/// of the weights, biases `1 x out`), overwriting. Equals what the generic tape gives for the
/// same loss (reverse-over-reverse) up to f32 summation order.
///
/// # Panics
/// If `mlp` is not shaped as in the forward pass, or a cotangent or gradient is misshapen.
/// (`mlp` must be the network `fwd` came from; the backward pass reuses the weights the
/// forward pass packed.)
pub fn step_backward(
    mlp: &ReluMlp<'_>,
    fwd: &StepForward,
    cot_d_surface: &[f32],
    cot_d_eikonal: &[f32],
    cot_grad_eikonal: ArrayView2<'_, f32>,
    grads: &mut [Array2<f32>],
) {
    let saved = &fwd.saved;
    let plan = &saved.plan;
    assert_eq!(&Plan::new(mlp, plan.features), plan, "network differs from the forward pass");
    assert_eq!(cot_d_surface.len(), fwd.d_surface.len(), "cotangent of d_surface");
    assert_eq!(cot_d_eikonal.len(), fwd.d_eikonal.len(), "cotangent of d_eikonal");
    assert_eq!(cot_grad_eikonal.dim(), fwd.grad_eikonal.dim(), "cotangent of grad_eikonal");
    let nl = plan.layers();
    assert_eq!(grads.len(), 2 * nl, "one weight and one bias gradient per layer");
    for l in 0..nl {
        assert_eq!(grads[2 * l].dim(), (plan.ins[l], plan.outs[l]), "layer {l}: weight gradient shape");
        assert_eq!(grads[2 * l + 1].dim(), (1, plan.outs[l]), "layer {l}: bias gradient shape");
    }
    let (kernel, wts) = (saved.kernel, &saved.wts);
    run(saved.parts.iter().collect(), |part| {
        let mut sc = lock(&part.scratch);
        sc.prepare(plan);
        let cs = &cot_d_surface[part.surface.clone()];
        let ce = &cot_d_eikonal[part.eikonal.clone()];
        let cg = cot_grad_eikonal.slice(s![part.eikonal.clone(), ..]);
        backward_part(kernel, plan, wts, part, &mut sc, cs, ce, cg);
        sc.finish();
    });
    let partials: Vec<MutexGuard<'_, Scratch>> = saved.parts.iter().map(|p| lock(&p.scratch)).collect();
    grads.par_chunks_exact_mut(2).enumerate().for_each(|(l, pair)| {
        let [gw, gb] = pair else { unreachable!("chunks of two") };
        gw.fill(0.0);
        gb.fill(0.0);
        for sc in &partials {
            gw.iter_mut().zip(&sc.gw[l]).for_each(|(g, &p)| *g += p);
            gb.iter_mut().zip(&sc.gb[l]).for_each(|(g, &p)| *g += p);
        }
    });
}

/// Surface and eikonal row ranges of each part: both sets split evenly, so every part does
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

#[allow(clippy::too_many_arguments)]
fn forward_part(
    kernel: Kernel,
    plan: &Plan,
    mlp: &ReluMlp<'_>,
    wts: &Weights,
    part: &mut Part,
    xs: ArrayView2<'_, f32>,
    xe: ArrayView2<'_, f32>,
    ds: &mut [f32],
    de: &mut [f32],
    mut ge: ArrayViewMut2<'_, f32>,
) {
    let (ns, ne, f) = (xs.nrows(), xe.nrows(), plan.features);
    copy(view_mut(&mut part.x, f, 0..ns, f), xs);
    copy(view_mut(&mut part.x, f, ns..ns + ne, f), xe);
    for c in chunks(ns) {
        forward_rows(kernel, plan, mlp, wts, &part.x, &mut part.h, c.clone(), &mut ds[c]);
    }
    for c in chunks(ne) {
        let rows = ns + c.start..ns + c.end;
        forward_rows(kernel, plan, mlp, wts, &part.x, &mut part.h, rows.clone(), &mut de[c.clone()]);
        input_grad_rows(kernel, plan, wts, &part.h, &mut part.u, rows, c.clone(), ge.slice_mut(s![c, ..]));
    }
}

/// `rows` through every layer: hidden outputs into `h`, distances into `d`.
#[allow(clippy::too_many_arguments)]
fn forward_rows(
    kernel: Kernel,
    plan: &Plan,
    mlp: &ReluMlp<'_>,
    wts: &Weights,
    x: &[f32],
    h: &mut [Vec<f32>],
    rows: Range<usize>,
    d: &mut [f32],
) {
    let (nl, f) = (plan.layers(), plan.features);
    for (l, &(_, b)) in mlp.layers.iter().enumerate() {
        let (done, rest) = h.split_at_mut(l);
        let a = if l == 0 {
            view(x, f, rows.clone(), f)
        } else {
            view(&done[l - 1], plan.ins[l], rows.clone(), plan.ins[l])
        };
        if l + 1 < nl {
            let (out, st) = (&mut rest[0], plan.stride(l));
            let epi = Epilogue { bias: Some(b), relu: true, ..Epilogue::default() };
            times(kernel, a, &wts.w[l], view_mut(out, st, rows.clone(), plan.outs[l]), epi);
            if plan.skip[l + 1] {
                let dst = view_mut(out, st, rows.clone(), st);
                copy(dst.slice_move(s![.., plan.outs[l]..]), view(x, f, rows.clone(), f));
            }
        } else {
            matvec(d, a, &wts.last, b[0]);
        }
    }
}

/// `u_l` of every hidden layer for eikonal `urows` (whose outputs are `hrows` of `h`), and
/// `dd/dE` into `ge`.
#[allow(clippy::too_many_arguments)]
fn input_grad_rows(
    kernel: Kernel,
    plan: &Plan,
    wts: &Weights,
    h: &[Vec<f32>],
    u: &mut [Vec<f32>],
    hrows: Range<usize>,
    urows: Range<usize>,
    mut ge: ArrayViewMut2<'_, f32>,
) {
    let nl = plan.layers();
    let wl = &wts.last;
    if nl == 1 {
        ge.rows_mut().into_iter().for_each(|mut r| r.assign(&ArrayView1::from(&wl[..])));
        return;
    }
    let top = nl - 2;
    let ht = plan.outs[top];
    let m = view(&h[top], plan.stride(top), hrows.clone(), ht);
    outer_masked(view_mut(&mut u[top], ht, urows.clone(), ht), None, &wl[..ht], m);
    if plan.skip[nl - 1] {
        ge.rows_mut().into_iter().for_each(|mut r| r.assign(&ArrayView1::from(&wl[ht..])));
    } else {
        ge.fill(0.0);
    }
    let add = Epilogue { accumulate: true, ..Epilogue::default() };
    for l in (0..nl - 1).rev() {
        let (lower, upper) = u.split_at_mut(l);
        let ul = view(&upper[0], plan.outs[l], urows.clone(), plan.outs[l]);
        if let Some(feat) = &wts.feat[l] {
            times(kernel, ul, feat, ge.view_mut(), add);
        }
        if let Some(back) = &wts.back[l] {
            let hp = plan.outs[l - 1];
            let m = view(&h[l - 1], plan.stride(l - 1), hrows.clone(), hp);
            let epi = Epilogue { mask: Some(m), ..Epilogue::default() };
            times(kernel, ul, back, view_mut(&mut lower[l - 1], hp, urows.clone(), hp), epi);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn backward_part(
    kernel: Kernel,
    plan: &Plan,
    wts: &Weights,
    part: &Part,
    sc: &mut Scratch,
    cs: &[f32],
    ce: &[f32],
    cg: ArrayView2<'_, f32>,
) {
    let ns = part.surface.len();
    for c in chunks(ns) {
        surface_rows(kernel, plan, wts, part, sc, c.clone(), &cs[c]);
    }
    for c in chunks(part.eikonal.len()) {
        let rows = ns + c.start..ns + c.end;
        eikonal_rows(kernel, plan, wts, part, sc, rows, c.clone(), &ce[c.clone()], cg.slice(s![c, ..]));
    }
}

/// Ordinary backward pass of surface `rows` with per-row cotangents `s` of `d`.
fn surface_rows(
    kernel: Kernel,
    plan: &Plan,
    wts: &Weights,
    part: &Part,
    sc: &mut Scratch,
    rows: Range<usize>,
    s: &[f32],
) {
    let Scratch { ping, pong, gw, gb, fresh } = sc;
    let (nl, n) = (plan.layers(), rows.len());
    let top = nl - 1;
    weighted_colsum(&mut gw[top], part.input(plan, top, rows.clone()), Some(s));
    gb[top][0] += s.iter().sum::<f32>();
    if nl == 1 {
        return;
    }
    let ht = plan.outs[nl - 2];
    let m = view(&part.h[nl - 2], plan.stride(nl - 2), rows.clone(), ht);
    outer_masked(view_mut(ping, ht, 0..n, ht), Some(s), &wts.last[..ht], m);
    for l in (0..nl - 1).rev() {
        let (o, i) = (plan.outs[l], plan.ins[l]);
        let delta = view(ping, o, 0..n, o);
        at_b(kernel, part.input(plan, l, rows.clone()), delta, view_mut(&mut gw[l], o, 0..i, o), !fresh[l]);
        fresh[l] = false;
        weighted_colsum(&mut gb[l], delta, None);
        if let Some(back) = &wts.back[l] {
            let hp = plan.outs[l - 1];
            let m = view(&part.h[l - 1], plan.stride(l - 1), rows.clone(), hp);
            let epi = Epilogue { mask: Some(m), ..Epilogue::default() };
            times(kernel, delta, back, view_mut(pong, hp, 0..n, hp), epi);
            std::mem::swap(ping, pong);
        }
    }
}

/// Both backward terms of eikonal rows (`hrows` of the saved outputs, `urows` of `u`): `C`
/// carried forward through the masked layers, and `dW_l += (s x_l + G_l)^T u_l`.
#[allow(clippy::too_many_arguments)]
fn eikonal_rows(
    kernel: Kernel,
    plan: &Plan,
    wts: &Weights,
    part: &Part,
    sc: &mut Scratch,
    hrows: Range<usize>,
    urows: Range<usize>,
    s: &[f32],
    cg: ArrayView2<'_, f32>,
) {
    let Scratch { ping, pong, gw, gb, fresh } = sc;
    let (nl, n, f) = (plan.layers(), urows.len(), plan.features);
    copy(view_mut(ping, f, 0..n, f), cg);
    for l in 0..nl {
        let gin = plan.ins[l];
        if l + 1 < nl {
            let (o, st) = (plan.outs[l], plan.stride(l));
            let epi = Epilogue { mask: Some(view(&part.h[l], st, hrows.clone(), o)), ..Epilogue::default() };
            times(kernel, view(ping, gin, 0..n, gin), &wts.w[l], view_mut(pong, st, 0..n, o), epi);
            if plan.skip[l + 1] {
                copy(view_mut(pong, st, 0..n, st).slice_move(s![.., o..]), cg);
            }
        }
        let a = part.input(plan, l, hrows.clone());
        add_scaled_rows(view_mut(ping, gin, 0..n, gin), s, a);
        let p = view(ping, gin, 0..n, gin);
        if l + 1 < nl {
            let o = plan.outs[l];
            let ul = view(&part.u[l], o, urows.clone(), o);
            at_b(kernel, p, ul, view_mut(&mut gw[l], o, 0..gin, o), !fresh[l]);
            fresh[l] = false;
            weighted_colsum(&mut gb[l], ul, Some(s));
        } else {
            weighted_colsum(&mut gw[l], p, None);
            gb[l][0] += s.iter().sum::<f32>();
        }
        std::mem::swap(ping, pong);
    }
}
