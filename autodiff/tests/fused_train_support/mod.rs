//! Shared by `fused_train.rs` (every SIMD kernel) and `fused_train_portable.rs`
//! (`NSR_GEMM=portable`): the fused training step on a chosen kernel against the generic tape
//! on the process's kernel, on the same network and loss.
//!
//! Why the masks agree: the tape's `linear` and the fused forward sum each output element over
//! k in one fixed order whatever the row blocking: the same kernel's, or, for two SIMD
//! kernels, the same order in both (`tests/gemm.rs` checks that they give the same bits). So
//! the pre-activations, and with them the ReLU masks, are bitwise equal on both paths; only
//! the backward sums differ in order.

use ndarray::{Array2, ArrayView2, ArrayViewMut2, s};
use nsr_autodiff::fused::{ReluMlp, RowCotangents, StepOutput, gradients_with, step_with};
use nsr_autodiff::gemm::Kernel;
use nsr_autodiff::{Tape, Var, concat, grad};
use std::ops::Range;
use std::sync::Mutex;

#[path = "../common/mod.rs"]
mod common;
pub use common::{Rng, kernels_like_tape};

/// A network as the tests hold it: weights, `1 x out` biases, skip layers.
pub struct Net {
    pub ws: Vec<Array2<f32>>,
    pub bs: Vec<Array2<f32>>,
    pub skips: Vec<usize>,
}

impl Net {
    /// `features -> hidden[0] -> ... -> 1`, He-uniform weights, small biases.
    pub fn new(rng: &mut Rng, features: usize, hidden: &[usize], skips: &[usize]) -> Net {
        let mut outs = hidden.to_vec();
        outs.push(1);
        let (mut ws, mut bs) = (Vec::new(), Vec::new());
        for (l, &out) in outs.iter().enumerate() {
            let fan_in = if l == 0 { features } else { outs[l - 1] + if skips.contains(&l) { features } else { 0 } };
            let bound = (6.0 / fan_in as f32).sqrt();
            ws.push(rng.array((fan_in, out), -bound, bound));
            bs.push(rng.array((1, out), -0.1, 0.1));
        }
        Net { ws, bs, skips: skips.to_vec() }
    }

    pub fn mlp(&self) -> ReluMlp<'_> {
        ReluMlp {
            layers: self.ws.iter().zip(&self.bs).map(|(w, b)| (w.view(), b.as_slice().unwrap())).collect(),
            skips: &self.skips,
        }
    }

    /// The same network on the tape, ReLU and concat ops as a user would write it.
    fn tape_forward(&self, x: &Var<f32>, params: &[Var<f32>]) -> Var<f32> {
        let n = self.ws.len();
        let mut h = x.clone();
        for l in 0..n {
            let input = if self.skips.contains(&l) { concat(&[&h, x], 1) } else { h.clone() };
            h = input.linear(&params[2 * l], &params[2 * l + 1], l + 1 < n);
        }
        h
    }
}

/// A loss of `(d_value, d_gradient, grad)` on the tape.
pub type Loss = dyn Fn(&Var<f32>, &Var<f32>, &Var<f32>) -> Var<f32>;

/// `sum(a d_s) + sum(b d_e) + sum(C G)`: its cotangents are `a`, `b`, `C` themselves.
pub fn linear_loss(a: Array2<f32>, b: Array2<f32>, c: Array2<f32>) -> Box<Loss> {
    Box::new(move |ds, de, g| {
        let t = ds.tape();
        ds.mul(&t.constant(a.clone()))
            .sum()
            .add(&de.mul(&t.constant(b.clone())).sum())
            .add(&g.mul(&t.constant(c.clone())).sum())
    })
}

/// The `points` loss (SPEC): mean |d_s| + 0.1 mean exp(-100 |d_e|) + 0.02 mean | |G J| - 1 |,
/// with a fixed `F x 3` map `J` standing in for the encoding's Jacobian.
pub fn sdf_loss(j: Array2<f32>) -> Box<Loss> {
    Box::new(move |ds, de, g| {
        let t = ds.tape();
        let surface = ds.abs().mean();
        let inter = de.abs().scale(-100.0).exp().mean();
        let eikonal = g.matmul(&t.constant(j.clone())).norm(1).shift(-1.0).abs().mean();
        surface.add(&inter.scale(0.1)).add(&eikonal.scale(0.02))
    })
}

/// The loss's cotangents at given values (a small tape of its own, as a training loop does).
fn cotangents(loss: &Loss, ds: &[f32], de: &[f32], g: ArrayView2<'_, f32>) -> (Vec<f32>, Vec<f32>, Array2<f32>) {
    let tape = Tape::new();
    let ds = tape.var(Array2::from_shape_vec((ds.len(), 1), ds.to_vec()).unwrap());
    let de = tape.var(Array2::from_shape_vec((de.len(), 1), de.to_vec()).unwrap());
    let g = tape.var(g.to_owned());
    let l = loss(&ds, &de, &g);
    let [cs, ce, cg] = grad(&[&l], &[&ds, &de, &g], false).unwrap().try_into().unwrap();
    (cs.value().iter().copied().collect(), ce.value().iter().copied().collect(), cg.value().clone())
}

/// One request the step made: eikonal or not, the rows, and the values it passed (`d`, and
/// `dd/dE` for eikonal rows).
type Asked = (bool, Range<usize>, Vec<f32>, Array2<f32>);

/// Cotangents fixed in advance, handed out by row; records what the step asked with.
struct Fixed<'a> {
    cs: &'a [f32],
    ce: &'a [f32],
    cg: &'a Array2<f32>,
    asked: Mutex<Vec<Asked>>,
}

impl RowCotangents for Fixed<'_> {
    fn value_rows(&self, rows: Range<usize>, d: &[f32], cot_d: &mut [f32]) {
        self.asked.lock().unwrap().push((false, rows.clone(), d.to_vec(), Array2::zeros((0, 0))));
        cot_d.copy_from_slice(&self.cs[rows]);
    }

    fn gradient_rows(
        &self,
        rows: Range<usize>,
        d: &[f32],
        grad: ArrayView2<'_, f32>,
        cot_d: &mut [f32],
        mut cot_grad: ArrayViewMut2<'_, f32>,
    ) {
        self.asked.lock().unwrap().push((true, rows.clone(), d.to_vec(), grad.to_owned()));
        cot_d.copy_from_slice(&self.ce[rows.clone()]);
        cot_grad.assign(&self.cg.slice(s![rows, ..]));
    }
}

/// Every row was asked for exactly once, with the values the step returned (bit for bit).
fn check_asked(asked: &mut [Asked], fwd: &StepOutput) {
    asked.sort_by_key(|(e, r, ..)| (*e, r.start));
    let (mut next_s, mut next_e) = (0, 0);
    for (eikonal, rows, d, g) in asked.iter() {
        let next = if *eikonal { &mut next_e } else { &mut next_s };
        assert_eq!(rows.start, *next, "rows asked twice or skipped");
        *next = rows.end;
        if *eikonal {
            assert_eq!(&d[..], &fwd.d_gradient[rows.clone()], "eikonal rows {rows:?}: d differs");
            assert_eq!(g, &fwd.grad.slice(s![rows.clone(), ..]), "eikonal rows {rows:?}: dd/dE differs");
        } else {
            assert_eq!(&d[..], &fwd.d_value[rows.clone()], "surface rows {rows:?}: d differs");
        }
    }
    assert_eq!((next_s, next_e), (fwd.d_value.len(), fwd.d_gradient.len()), "not every row was asked for");
}

/// `max |a - b| / max |b|` (norm-wise relative error; 0 for empty arrays).
fn rel(a: impl IntoIterator<Item = f32>, b: impl IntoIterator<Item = f32> + Clone) -> f32 {
    if b.clone().into_iter().next().is_none() {
        return 0.0;
    }
    let scale = b.clone().into_iter().fold(0.0f32, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "reference is all zeros: the check would be vacuous");
    a.into_iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Runs one step both ways (the fused one on `kernel`) and returns the worst norm-wise
/// relative error of `d` (each set), `dd/dE` and the gradient.
pub fn compare(kernel: Kernel, net: &Net, xs: &Array2<f32>, xe: &Array2<f32>, loss: &Loss) -> f32 {
    // Tape: d on both sets, dd/dE with create_graph, the loss, then gradients of the weights.
    let tape = Tape::new();
    let params: Vec<Var<f32>> =
        net.ws.iter().zip(&net.bs).flat_map(|(w, b)| [tape.var(w.clone()), tape.var(b.clone())]).collect();
    let ds = net.tape_forward(&tape.constant(xs.clone()), &params);
    let xe_var = tape.var(xe.clone());
    let de = net.tape_forward(&xe_var, &params);
    let [g] = grad(&[&de.sum()], &[&xe_var], true).unwrap().try_into().unwrap();
    let l = loss(&ds, &de, &g);
    let want = grad(&[&l], &params.iter().collect::<Vec<_>>(), false).unwrap();

    // The fused step asks for cotangents chunk by chunk; these come from the tape loss at the
    // tape's values (every loss here is a mean of per-row terms, so a row's cotangent depends
    // on its own values only; the fused values differ from them by rounding, checked below).
    let (cs, ce, cg) =
        cotangents(loss, ds.value().as_slice().unwrap(), de.value().as_slice().unwrap(), g.value().view());
    let mlp = net.mlp();
    let cot = Fixed { cs: &cs, ce: &ce, cg: &cg, asked: Mutex::new(Vec::new()) };
    let mut got: Vec<Array2<f32>> = want.iter().map(|w| Array2::from_elem(w.shape(), f32::NAN)).collect();
    let fwd = step_with(kernel, &mlp, xs.view(), xe.view(), &cot, &mut got);
    check_asked(&mut cot.asked.lock().unwrap(), &fwd);
    let (d_only, g_only) = gradients_with(kernel, &mlp, xe.view());
    assert_eq!(d_only, fwd.d_gradient, "gradients() differs from the step's first half");
    assert_eq!(g_only, fwd.grad, "gradients() differs from the step's first half");

    let worst = rel(fwd.d_value.iter().copied(), ds.value().iter().copied())
        .max(rel(fwd.d_gradient.iter().copied(), de.value().iter().copied()))
        .max(rel(fwd.grad.iter().copied(), g.value().iter().copied()));
    // Gradients: norm-wise over the whole parameter vector. Per tensor would be ill-conditioned
    // for the output bias, a single sum of signed per-row cotangents that cancels to ~1/50 of
    // its terms' size.
    assert!(got.iter().flatten().all(|v| v.is_finite()), "non-finite gradient (an entry left unwritten?)");
    let g: Vec<f32> = got.iter().flatten().copied().collect();
    let w: Vec<f32> = want.iter().flat_map(|w| w.value().iter().copied()).collect();
    worst.max(rel(g, w))
}

/// Both losses, with and without skips, on row counts that straddle the chunk (128 rows; in
/// a one-thread pool the 1100 + 1030 rows make 4 parts of more than 256 rows each), the
/// kernels' 6- and 12-row tiles and 16-, 32- and 64-column panels (widths 29 to 45), and an uneven
/// split over parts; also a single layer. The fused step runs on `kernel`.
pub fn run_all(kernel: Kernel, tol: f32) {
    let f = 7;
    let mut rng = Rng::new(3);
    let cases: [(&[usize], &[usize]); 4] =
        [(&[37, 45, 33], &[]), (&[37, 45, 33], &[2]), (&[29, 31], &[1, 2]), (&[], &[])];
    for (hidden, skips) in cases {
        let net = Net::new(&mut rng, f, hidden, skips);
        for (ns, ne) in [(1100, 1030), (300, 277), (1, 13), (0, 5)] {
            let xs = rng.array((ns, f), -1.0, 1.0);
            let xe = rng.array((ne, f), -1.0, 1.0);
            let lin = linear_loss(
                rng.array((ns, 1), -1.0, 1.0),
                rng.array((ne, 1), -1.0, 1.0),
                rng.array((ne, f), -1.0, 1.0),
            );
            let sdf = sdf_loss(rng.array((f, 3), -1.0, 1.0));
            for (name, loss) in [("linear", &lin), ("sdf", &sdf)] {
                if ns == 0 && name == "sdf" {
                    continue; // mean over no surface rows is NaN on the tape.
                }
                let err = compare(kernel, &net, &xs, &xe, loss.as_ref());
                eprintln!("{kernel}: hidden {hidden:?} skips {skips:?} rows {ns}+{ne} {name}: rel err {err:.2e}");
                assert!(
                    err <= tol,
                    "{kernel}: hidden {hidden:?} skips {skips:?} rows {ns}+{ne} {name}: rel err {err:e} > {tol:e}"
                );
            }
        }
    }
}
