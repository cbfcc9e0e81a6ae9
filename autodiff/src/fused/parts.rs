//! How the fused schedules split rows over the cores: in parts, each run [`TRAIN_CHUNK_ROWS`]
//! rows at a time through a whole pass with a [`Workspace`] of its own (a chunk's activations,
//! scratch, and weight-gradient partials), the partials added up in the parts' order at the
//! end, so results do not depend on timing. The workspaces are recycled between calls, so a
//! call faults in no fresh pages.

use super::elementwise::view;
use super::net::Plan;
use crate::ftz::FtzGuard;
use ndarray::{Array2, ArrayView2, ArrayViewMut2, Axis};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::{Mutex, MutexGuard};

/// Rows a part runs through a whole pass at a time: a chunk's outputs and `u` of all layers
/// (768 KiB for 6 x 128), the packed weights (~0.7 MiB) and the gradient partials (~0.4 MiB)
/// together fit the 2 MiB L2. Measured on the training step against 256 rows (which spill):
/// 2-5% faster.
pub const TRAIN_CHUNK_ROWS: usize = 128;

/// Fewest rows worth a part of their own (a rayon fork costs ~10 us, a 128-row chunk ~100 us).
const MIN_PART_ROWS: usize = 128;

/// Parts per worker thread: with one each, a pass waits for whichever core was shared with
/// another process; more cost one more weight-gradient partial (~0.4 MB) each to add up.
const PARTS_PER_THREAD: usize = 2;

/// Workspaces kept for reuse (a few steps' worth on a many-core machine).
const POOL_MAX: usize = 64;

/// One part's chunk buffers and weight-gradient partials.
#[derive(Default)]
pub(super) struct Workspace {
    pub acts: Acts,
    pub sc: Scratch,
}

/// A chunk's saved activations.
#[derive(Default)]
pub(super) struct Acts {
    /// Features, `F` wide.
    pub x: Vec<f32>,
    /// Output of each hidden layer, row stride [`Plan::stride`] (features appended when the
    /// next layer is a skip).
    pub h: Vec<Vec<f32>>,
    /// `u_l` of each hidden layer (the training step's gradient-row chunks).
    pub u: Vec<Vec<f32>>,
}

/// A chunk's scratch and the part's weight-gradient partials.
#[derive(Default)]
pub(super) struct Scratch {
    pub ping: Vec<f32>,
    pub pong: Vec<f32>,
    /// The chunk's cotangents of the output (the training step's value `d`).
    pub s: Vec<f32>,
    /// The chunk's cotangents of `dd/dE`, `F` wide.
    pub cg: Vec<f32>,
    /// `dW_l` partial, `in x out` row-major (`out x in` for a narrow last layer, see
    /// [`Plan::transposed_top`]).
    pub gw: Vec<Vec<f32>>,
    /// Whether hidden layer `l`'s `gw` is still unwritten (its first product overwrites it,
    /// sparing a zero fill of every partial per call).
    pub fresh: Vec<bool>,
    /// `db_l` partial.
    pub gb: Vec<Vec<f32>>,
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
    /// `parts` workspaces sized for `plan`, from the pool where it has them; `gradients` sizes
    /// the training step's input-gradient buffers too.
    pub fn take(parts: usize, plan: &Plan, gradients: bool) -> Vec<Workspace> {
        let mut workspaces: Vec<Workspace> = {
            let mut pool = lock(&POOL);
            (0..parts).map(|_| pool.pop().unwrap_or_default()).collect()
        };
        workspaces.iter_mut().for_each(|ws| ws.prepare(plan, gradients));
        workspaces
    }

    /// Returns workspaces to the pool.
    pub fn recycle(workspaces: Vec<Workspace>) {
        let mut pool = lock(&POOL);
        for ws in workspaces {
            if pool.len() < POOL_MAX {
                pool.push(ws);
            }
        }
    }

    fn prepare(&mut self, plan: &Plan, gradients: bool) {
        let (c, f, hidden) = (TRAIN_CHUNK_ROWS, plan.features, plan.layers() - 1);
        let Workspace { acts, sc } = self;
        fit(&mut acts.x, c * f);
        acts.h.resize_with(hidden, Vec::new);
        acts.u.resize_with(if gradients { hidden } else { 0 }, Vec::new);
        for l in 0..hidden {
            fit(&mut acts.h[l], c * plan.stride(l));
            if gradients {
                fit(&mut acts.u[l], c * plan.outs[l]);
            }
        }
        fit(&mut sc.ping, c * plan.widest());
        fit(&mut sc.pong, c * plan.widest());
        fit(&mut sc.s, c);
        fit(&mut sc.cg, if gradients { c * f } else { 0 });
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
    pub fn input(&self, plan: &Plan, l: usize, n: usize) -> ArrayView2<'_, f32> {
        if l == 0 {
            view(&self.x, plan.features, 0..n, plan.features)
        } else {
            view(&self.h[l - 1], plan.ins[l], 0..n, plan.ins[l])
        }
    }
}

impl Scratch {
    /// Zeros the partials no row wrote (a part without rows).
    pub fn finish(&mut self) {
        for (gw, fresh) in self.gw.iter_mut().zip(&self.fresh) {
            if *fresh {
                gw.fill(0.0);
            }
        }
    }
}

/// Adds up the parts' weight-gradient partials into `grads` (order w0, b0, w1, b1, ...; shapes
/// of the weights, biases `1 x out`), overwriting, layers in parallel.
pub(super) fn sum_partials(plan: &Plan, workspaces: &[Workspace], grads: &mut [Array2<f32>]) {
    let top = plan.layers() - 1;
    grads.par_chunks_exact_mut(2).enumerate().for_each(|(l, pair)| {
        let [gw, gb] = pair else { unreachable!("chunks of two") };
        let parts = workspaces.iter().map(|ws| &ws.sc.gw[l][..]);
        if l == top && plan.transposed_top() {
            let mut t = Array2::zeros((plan.outs[l], plan.ins[l]));
            sum_into(&mut t, parts);
            gw.assign(&t.t());
        } else {
            sum_into(gw, parts);
        }
        sum_into(gb, workspaces.iter().map(|ws| &ws.sc.gb[l][..]));
    });
}

/// `out = sum of parts` (row-major partials), in the parts' order.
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

/// Row ranges of each part for two sets of rows (`a` and `b` rows): both split evenly, so every
/// part does the same mix of work, into [`PARTS_PER_THREAD`] parts per worker so that rayon can
/// rebalance when a core is busy with something else. At least one part.
pub(super) fn partition(a: usize, b: usize) -> Vec<(Range<usize>, Range<usize>)> {
    let threads = rayon::current_num_threads().max(1);
    let parts = (PARTS_PER_THREAD * threads).min((a + b).div_ceil(MIN_PART_ROWS)).max(1);
    let (ca, cb) = (a.div_ceil(parts), b.div_ceil(parts));
    (0..parts).map(|p| ((p * ca).min(a)..((p + 1) * ca).min(a), (p * cb).min(b)..((p + 1) * cb).min(b))).collect()
}

/// `rest` cut into consecutive pieces of the given lengths.
pub(super) fn split_slice(mut rest: &mut [f32], lens: impl Iterator<Item = usize>) -> Vec<&mut [f32]> {
    lens.map(|n| {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(n);
        rest = tail;
        head
    })
    .collect()
}

/// `rest` cut into consecutive row blocks of the given lengths.
pub(super) fn split_rows<'a>(
    rest: ArrayViewMut2<'a, f32>,
    lens: impl Iterator<Item = usize>,
) -> Vec<ArrayViewMut2<'a, f32>> {
    let mut rest = Some(rest);
    lens.map(|n| {
        let (head, tail) = rest.take().expect("one view per part").split_at(Axis(0), n);
        rest = Some(tail);
        head
    })
    .collect()
}

/// Runs each job on its own rayon task (inline when there is one), denormals flushed.
pub(super) fn run<J: Send>(jobs: Vec<J>, f: impl Fn(J) + Sync + Send) {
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
pub(super) fn chunks(n: usize) -> impl Iterator<Item = Range<usize>> {
    (0..n).step_by(TRAIN_CHUNK_ROWS).map(move |a| a..(a + TRAIN_CHUNK_ROWS).min(n))
}
