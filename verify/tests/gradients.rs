//! Gradient checks of the autodiff crate: every op's backward rule (and the backward rule of
//! its backward rule) against central finite differences in f64, and the shipped `points` training
//! loss end to end (`nsr_train::points::loss_var`: the shipped encoding, network and SPEC section 1
//! losses, surface + 0.1 inter + 0.02 eikonal, plus the normal term).
//!
//! Error measure: `|a - f| / max(|a|, |f|, FLOOR)` with `FLOOR = 1e-3`. Central differences with
//! step h have truncation error `h^2/6 |L'''|` and rounding error about `eps |L| / h`
//! (eps = 1.1e-16); for the O(1) losses below with h = 1e-5 both are below 1e-10 absolute, so
//! the floor keeps the 1e-6 bar (issue 3) sensitive to any rule error above 1e-9 while not
//! asking relative accuracy of components that are zero up to rounding.

use nsr_autodiff::ndarray::{Array2, array};
use nsr_autodiff::{Real, Tape, Var, concat, grad, where_};
use nsr_render::Ray;
use nsr_render::volume::{Density, DensityKind, Positive, Stratified, VolSdf};
use nsr_sdf::Vec3;
use nsr_train::images::{self, GeometryWeights, ImageBatch, Selection};
use nsr_train::model::{Activation, HashGrid, Init, NetworkConfig, RadianceConfig, RadianceNetwork};
use nsr_train::points::{Batch, LossWeights, loss_var};
use rand::SeedableRng;

/// Issue 3's acceptance bar for f64 gradients against finite differences.
const TOL: f64 = 1e-6;
const FLOOR: f64 = 1e-3;
/// FD step for the op checks: balances truncation (h^2) against rounding (1/h), see above.
const H: f64 = 1e-5;

/// SplitMix64: a tiny seeded generator so the fixtures are reproducible without extra crates.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    fn array(&mut self, shape: (usize, usize), lo: f64, hi: f64) -> Array2<f64> {
        Array2::from_shape_simple_fn(shape, || self.uniform(lo, hi))
    }
    /// Values in ±[lo, hi]: away from a kink at 0 by more than any FD step.
    fn signed(&mut self, shape: (usize, usize), lo: f64, hi: f64) -> Array2<f64> {
        Array2::from_shape_simple_fn(shape, || {
            let v = self.uniform(lo, hi);
            if self.next_f64() < 0.5 { -v } else { v }
        })
    }
}

fn rel_err(a: f64, f: f64) -> f64 {
    (a - f).abs() / a.abs().max(f.abs()).max(FLOOR)
}

type Op = dyn Fn(&[Var<f64>]) -> Var<f64>;

/// `L(x) = sum(w * f(x))`, evaluated without recording.
fn weighted_loss(f: &Op, xs: &[Array2<f64>], w: &Array2<f64>) -> f64 {
    let tape = Tape::new();
    let vars: Vec<_> = xs.iter().map(|x| tape.constant(x.clone())).collect();
    let y = f(&vars);
    (&y.value().clone() * w).sum()
}

/// `L2(x, w) = sum_i <v_i, dL/dx_i>` where `L = sum(w * f(x))`: the first-order gradient
/// contracted with fixed directions, whose own gradient needs the backward of the backward.
fn second_loss(
    f: &Op,
    xs: &[Array2<f64>],
    w: &Array2<f64>,
    vs: &[Array2<f64>],
    record: bool,
) -> (f64, Vec<Array2<f64>>) {
    let tape = Tape::new();
    let vars: Vec<_> = xs.iter().map(|x| tape.var(x.clone())).collect();
    let wv = tape.var(w.clone());
    let l = f(&vars).mul(&wv).sum();
    let refs: Vec<&Var<f64>> = vars.iter().collect();
    let gs = grad(&[&l], &refs, record).unwrap();
    let mut l2 = tape.scalar(0.0);
    for (g, v) in gs.iter().zip(vs) {
        l2 = l2.add(&g.mul(&tape.constant(v.clone())).sum());
    }
    if !record {
        return (l2.item(), Vec::new());
    }
    let mut all = refs.clone();
    all.push(&wv);
    let hs = grad(&[&l2], &all, false).unwrap();
    (l2.item(), hs.into_iter().map(|h| h.value().clone()).collect())
}

/// Max relative error of analytic vs central-difference gradients of `eval` at `points`.
fn fd_compare(eval: &dyn Fn(&[Array2<f64>]) -> f64, points: &[Array2<f64>], analytic: &[Array2<f64>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (k, a) in analytic.iter().enumerate() {
        for idx in 0..a.len() {
            let mut plus = points.to_vec();
            let mut minus = points.to_vec();
            let (r, c) = (idx / a.ncols(), idx % a.ncols());
            plus[k][[r, c]] += H;
            minus[k][[r, c]] -= H;
            let fd = (eval(&plus) - eval(&minus)) / (2.0 * H);
            worst = worst.max(rel_err(a[[r, c]], fd));
        }
    }
    worst
}

/// First- and second-order checks of one op at `xs`.
fn check(name: &str, f: &Op, xs: Vec<Array2<f64>>, second: bool) {
    let mut rng = Rng(name.bytes().fold(7u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64)));
    let out_shape = {
        let tape = Tape::new();
        let vars: Vec<_> = xs.iter().map(|x| tape.constant(x.clone())).collect();
        f(&vars).shape()
    };
    let w = rng.array(out_shape, -1.0, 1.0);

    // First order: dL/dx against FD of L.
    let tape = Tape::new();
    let vars: Vec<_> = xs.iter().map(|x| tape.var(x.clone())).collect();
    let l = f(&vars).mul(&tape.constant(w.clone())).sum();
    assert!((l.item() - weighted_loss(f, &xs, &w)).abs() < 1e-12, "{name}: recorded and unrecorded forward differ");
    let refs: Vec<&Var<f64>> = vars.iter().collect();
    let gs: Vec<_> = grad(&[&l], &refs, false).unwrap().iter().map(|g| g.value().clone()).collect();
    for (g, x) in gs.iter().zip(&xs) {
        assert_eq!(g.dim(), x.dim(), "{name}: gradient shape");
    }
    let err = fd_compare(&|p| weighted_loss(f, p, &w), &xs, &gs);
    assert!(err <= TOL, "{name}: first-order max rel err {err:e}");

    if !second {
        return;
    }
    // Second order: d/d(x, w) of <v, dL/dx>, with the backward pass recorded.
    let vs: Vec<_> = xs.iter().map(|x| rng.array(x.dim(), -1.0, 1.0)).collect();
    let (l2, hs) = second_loss(f, &xs, &w, &vs, true);
    let (l2_plain, _) = second_loss(f, &xs, &w, &vs, false);
    assert!((l2 - l2_plain).abs() < 1e-12, "{name}: create_graph changed the gradient");
    let mut points = xs.clone();
    points.push(w.clone());
    let n = xs.len();
    let eval = |p: &[Array2<f64>]| second_loss(f, &p[..n], &p[n], &vs, false).0;
    let err = fd_compare(&eval, &points, &hs);
    assert!(err <= TOL, "{name}: second-order max rel err {err:e}");
}

fn unary(name: &str, f: impl Fn(&Var<f64>) -> Var<f64> + 'static, x: Array2<f64>) {
    check(name, &move |v: &[Var<f64>]| f(&v[0]), vec![x], true);
}

/// Binary ops on every broadcasting pattern of a 3x4 against its row, column, scalar and itself.
fn binary(name: &str, f: impl Fn(&Var<f64>, &Var<f64>) -> Var<f64> + Clone + 'static, lo: f64, hi: f64) {
    let mut rng = Rng(42);
    for (sa, sb) in [((3, 4), (3, 4)), ((3, 4), (1, 4)), ((3, 4), (3, 1)), ((1, 4), (3, 1)), ((1, 1), (3, 4))] {
        let a = rng.signed(sa, 0.3, 1.5);
        let b = rng.array(sb, lo, hi);
        let f = f.clone();
        check(
            &format!("{name} {sa:?}x{sb:?}"),
            &move |v: &[Var<f64>]| f(&v[0], &v[1]),
            vec![a.clone(), b.clone()],
            true,
        );
        let f2 = move |v: &[Var<f64>]| v[1].mul(&v[0]).add(&v[0]);
        check(&format!("{name} operand order {sb:?}x{sa:?}"), &f2, vec![b, a], true);
    }
}

#[test]
fn add_sub_mul_div_broadcast() {
    binary("add", |a, b| a.add(b), -1.0, 1.0);
    binary("sub", |a, b| a.sub(b), -1.0, 1.0);
    binary("mul", |a, b| a.mul(b), -1.0, 1.0);
    // Denominators in [0.5, 2]: away from the pole at 0.
    binary("div", |a, b| a.div(b), 0.5, 2.0);
    binary("div reversed", |a, b| b.div(a), -1.0, 1.0);
}

#[test]
fn smooth_unary_ops() {
    let mut rng = Rng(1);
    let x = rng.array((3, 4), -1.5, 1.5);
    let pos = rng.array((3, 4), 0.5, 2.0);
    unary("neg", |x| x.neg(), x.clone());
    unary("affine", |x| x.affine(-2.5, 0.75), x.clone());
    unary("exp", |x| x.exp(), x.clone());
    unary("expm1", |x| x.expm1(), x.clone());
    unary("sin", |x| x.sin(), x.clone());
    unary("cos", |x| x.cos(), x.clone());
    unary("square", |x| x.square(), x.clone());
    unary("sigmoid", |x| x.sigmoid(), x.clone());
    unary("softplus beta 1", |x| x.softplus(1.0), x.clone());
    unary("softplus beta 10", |x| x.softplus(10.0), x.clone());
    unary("log", |x| x.log(), pos.clone());
    unary("sqrt", |x| x.sqrt(), pos);
    // Tails of the stable forms: |beta x| up to 60 must neither overflow nor lose the gradient.
    unary("softplus tails", |x| x.softplus(40.0), array![[-1.5, -0.4, 0.4, 1.5]]);
    unary("sigmoid tails", |x| x.sigmoid(), array![[-30.0, -8.0, 8.0, 30.0]]);
}

#[test]
fn piecewise_ops_away_from_kinks() {
    let mut rng = Rng(2);
    // Magnitudes >= 0.2 (>> H) keep every FD stencil on one side of the kink.
    let x = rng.signed((3, 4), 0.2, 1.5);
    unary("relu", |x| x.relu(), x.clone());
    unary("abs", |x| x.abs(), x.clone());
    let mut c = rng.signed((3, 4), 0.05, 1.5);
    c.mapv_inplace(|v| if (v.abs() - 0.5).abs() < 0.05 { v * 1.3 } else { v });
    unary("clamp", |x| x.clamp(-0.5, 0.5), c);
    let mut rng = Rng(3);
    for (sa, sb) in [((3, 4), (3, 4)), ((3, 4), (1, 4)), ((3, 1), (3, 4))] {
        let a = rng.array(sa, -1.0, 1.0);
        let mut b = rng.array(sb, -1.0, 1.0);
        // Keep |a - b| >= 0.1 for every broadcast pair so no tie is within an FD step.
        let bb = b.broadcast((3, 4)).unwrap().to_owned();
        let ab = a.broadcast((3, 4)).unwrap().to_owned();
        if ab.iter().zip(bb.iter()).any(|(x, y)| (x - y).abs() < 0.1) {
            b.mapv_inplace(|v| v + 3.0);
        }
        let pair = vec![a, b];
        check(&format!("maximum {sa:?}x{sb:?}"), &|v: &[Var<f64>]| v[0].maximum(&v[1]), pair.clone(), true);
        check(&format!("minimum {sa:?}x{sb:?}"), &|v: &[Var<f64>]| v[0].minimum(&v[1]), pair, true);
    }
    let cond = array![[true, false, true, false], [false, false, true, true], [true, true, false, true]];
    let f = move |v: &[Var<f64>]| where_(&cond, &v[0], &v[1]).square();
    check("where", &f, vec![rng.array((3, 4), -1.0, 1.0), rng.array((1, 4), -1.0, 1.0)], true);
}

#[test]
fn reductions_and_scans() {
    let mut rng = Rng(4);
    let x = rng.array((4, 5), -1.0, 1.0);
    // Squares make the second derivative of each linear op non-trivial.
    unary("sum", |x| x.square().sum(), x.clone());
    unary("sum axis 0", |x| x.square().sum_axis(0), x.clone());
    unary("sum axis 1", |x| x.square().sum_axis(1), x.clone());
    unary("mean", |x| x.square().mean(), x.clone());
    unary("mean axis 0", |x| x.square().mean_axis(0), x.clone());
    unary("mean axis 1", |x| x.square().mean_axis(1), x.clone());
    unary("broadcast_to", |x| x.sum_axis(1).broadcast_to((4, 3)).square(), x.clone());
    for axis in 0..2 {
        for exclusive in [false, true] {
            unary(&format!("cumsum {axis} {exclusive}"), move |x| x.cumsum(axis, exclusive).square(), x.clone());
            unary(
                &format!("cumsum_reverse {axis} {exclusive}"),
                move |x| x.cumsum_reverse(axis, exclusive).square(),
                x.clone(),
            );
        }
        unary(&format!("norm {axis}"), move |x| x.norm(axis), x.clone());
        unary(&format!("norm squared {axis}"), move |x| x.norm(axis).square().exp(), x.clone());
    }
}

#[test]
fn structural_ops() {
    let mut rng = Rng(5);
    let x = rng.array((4, 5), -1.0, 1.0);
    unary("slice rows", |x| x.slice(0, 1, 3).square(), x.clone());
    unary("slice cols", |x| x.slice(1, 2, 5).square(), x.clone());
    unary("embed", |x| x.embed(1, 2, 9).square().exp(), x.clone());
    unary("reshape", |x| x.reshape((2, 10)).square().sum_axis(0), x.clone());
    unary("transpose", |x| x.t().square().cumsum(1, false), x.clone());
    unary("index_select rows", |x| x.index_select(0, &[3, 0, 3, 1]).square(), x.clone());
    unary("index_select cols", |x| x.index_select(1, &[4, 4, 0]).square(), x.clone());
    unary("index_add rows", |x| x.index_add(0, &[2, 0, 2, 1], 3).square(), x.clone());
    unary("index_add cols", |x| x.index_add(1, &[1, 1, 0, 3, 0], 4).square(), x.clone());
    for axis in 0..2 {
        let parts = vec![rng.array((3, 2), -1.0, 1.0), rng.array((3, 2), -1.0, 1.0), rng.array((3, 2), -1.0, 1.0)];
        let f = move |v: &[Var<f64>]| concat(&[&v[0], &v[1].square(), &v[2]], axis).sin();
        check(&format!("concat {axis}"), &f, parts, true);
    }
    // One part is passed through as it is (no copy): still the identity, first and second order.
    unary("concat of one part", |x| concat(&[&x.square()], 1).sin(), x.clone());
}

#[test]
fn matmul_all_transposes() {
    let mut rng = Rng(6);
    for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
        let a = if ta { rng.array((4, 3), -1.0, 1.0) } else { rng.array((3, 4), -1.0, 1.0) };
        let b = if tb { rng.array((2, 4), -1.0, 1.0) } else { rng.array((4, 2), -1.0, 1.0) };
        // The square makes the product's second derivative (cross terms) appear.
        let f = move |v: &[Var<f64>]| v[0].matmul_t(&v[1], ta, tb).square();
        check(&format!("matmul {ta} {tb}"), &f, vec![a, b], true);
    }
}

#[test]
fn fused_linear_layer_and_relu_grad() {
    let mut rng = Rng(7);
    for relu in [false, true] {
        // Inputs away from 0 keep preactivations off the ReLU kink for this seed (checked below).
        let x = rng.signed((5, 3), 0.2, 1.0);
        let w = rng.signed((3, 4), 0.2, 1.0);
        let b = rng.signed((1, 4), 0.2, 1.0);
        let z = x.dot(&w) + &b;
        assert!(z.iter().all(|v| v.abs() > 1e-3), "preactivation too close to the kink");
        // The square gives the layer's second derivative in x and W (ReLU itself has none).
        let f = move |v: &[Var<f64>]| v[0].linear(&v[1], &v[2], relu).square();
        check(&format!("linear relu={relu}"), &f, vec![x, w, b], true);
    }
    let g = rng.array((3, 4), -1.0, 1.0);
    let x = rng.signed((3, 4), 0.2, 1.0);
    check("relu_grad", &|v: &[Var<f64>]| v[0].relu_grad(&v[1]).square(), vec![g, x], true);
}

/// The shipped `points` network: its harmonic encoding (4 frequencies) and MLP, here 3 hidden layers of 12 with
/// the encoding appended at layer 2, so the skip path is checked too.
fn network(activation: Activation) -> NetworkConfig {
    NetworkConfig { harmonic_freqs: 4, hidden_layers: 3, hidden_width: 12, skips: vec![2], activation, hash_grid: None }
}

/// Weights for `cfg` in layer order, Kaiming-uniform so activations stay O(1) through the layers.
fn make_weights(rng: &mut Rng, cfg: &NetworkConfig) -> Vec<Array2<f64>> {
    let mut params = Vec::new();
    for (fan_in, fan_out) in cfg.mlp().layer_shapes() {
        let bound = (6.0 / fan_in as f64).sqrt();
        params.push(rng.array((fan_in, fan_out), -bound, bound));
        params.push(rng.array((1, fan_out), -0.1, 0.1));
    }
    params
}

/// Cloud points, their unit normals and random points in the SPEC bounds.
struct Fixture {
    surface: Array2<f64>,
    normals: Array2<f64>,
    random: Array2<f64>,
}

fn make_fixture(rng: &mut Rng, n: usize) -> Fixture {
    let mut normals = rng.array((n, 3), -1.0, 1.0);
    for mut r in normals.rows_mut() {
        let len = r.dot(&r).sqrt();
        r.mapv_inplace(|v| v / len);
    }
    Fixture { surface: rng.array((n, 3), -1.0, 1.0), normals, random: rng.array((n, 3), -4.0, 4.0) }
}

/// The shipped loss (`nsr_train::points::loss_var`, what `tape_step` trains with) at `weights`, with the tape
/// and the weights' leaves on it.
fn shipped_loss<T: Real>(
    cfg: &NetworkConfig,
    weights: &[Array2<T>],
    f: &Fixture,
    lw: &LossWeights,
) -> (Tape<T>, Vec<Var<T>>, Var<T>) {
    let tape = Tape::new();
    let vars: Vec<_> = weights.iter().map(|p| tape.var(p.clone())).collect();
    let (surface, normals, random) = (cast::<T>(&f.surface), cast::<T>(&f.normals), cast::<T>(&f.random));
    let batch = Batch { surface: surface.view(), normals: Some(normals.view()), random: random.view() };
    let (loss, _) = loss_var(cfg, &vars, &batch, lw);
    (tape, vars, loss)
}

fn loss_value(cfg: &NetworkConfig, weights: &[Array2<f64>], f: &Fixture, lw: &LossWeights) -> f64 {
    shipped_loss(cfg, weights, f, lw).2.item()
}

fn cast<T: Real>(a: &Array2<f64>) -> Array2<T> {
    a.mapv(T::from_f64)
}

fn check_points_loss(activation: Activation, seed: u64) {
    let mut rng = Rng(seed);
    let cfg = network(activation);
    let weights = make_weights(&mut rng, &cfg);
    let fixture = make_fixture(&mut rng, 6);
    // SPEC weights, and a normal term so every loss term the shipped code has is differentiated.
    let lw = LossWeights { inter: 0.1, eikonal: 0.02, normal: 0.05 };
    let (_tape, vars, loss) = shipped_loss(&cfg, &weights, &fixture, &lw);
    let refs: Vec<&Var<f64>> = vars.iter().collect();
    let grads: Vec<_> = grad(&[&loss], &refs, false).unwrap().iter().map(|g| g.value().clone()).collect();

    // Central differences at h and 2h. Away from the loss's kinks (ReLU, |.|) both have truncation error
    // ~h^2 |L'''| and rounding error ~eps |L| / h, ~1e-10 here, so they agree to ~1e-9; a stencil that crosses a
    // kink breaks that agreement by the slope's jump, so `spread` below vouches for the fixture.
    let h = 1e-6;
    let fd = |k: usize, r: usize, c: usize, h: f64| {
        let (mut plus, mut minus) = (weights.clone(), weights.clone());
        plus[k][[r, c]] += h;
        minus[k][[r, c]] -= h;
        (loss_value(&cfg, &plus, &fixture, &lw) - loss_value(&cfg, &minus, &fixture, &lw)) / (2.0 * h)
    };
    let (mut worst, mut spread): (f64, f64) = (0.0, 0.0);
    for (k, g) in grads.iter().enumerate() {
        for idx in 0..g.len() {
            let (r, c) = (idx / g.ncols(), idx % g.ncols());
            let (a, b) = (fd(k, r, c, h), fd(k, r, c, 2.0 * h));
            spread = spread.max((a - b).abs());
            worst = worst.max(rel_err(g[[r, c]], a));
        }
    }
    assert!(spread <= 1e-8, "a finite-difference stencil crosses a kink (spread {spread:e}): pick another seed");
    assert!(worst <= TOL, "points loss gradient max rel err {worst:e}");

    // The same loss in f32. Unit roundoff 6e-8, accumulated over sums of <= 39 terms through 4 layers and the
    // double backward, stays below 1e-4 relative for an O(1) loss.
    let weights32: Vec<Array2<f32>> = weights.iter().map(cast).collect();
    let (_tape32, vars32, loss32) = shipped_loss(&cfg, &weights32, &fixture, &lw);
    let refs32: Vec<&Var<f32>> = vars32.iter().collect();
    let grads32 = grad(&[&loss32], &refs32, false).unwrap();
    let loss_err = (loss32.item() as f64 - loss.item()).abs() / loss.item().abs();
    let gmax = grads.iter().flat_map(|g| g.iter()).fold(0.0f64, |m, v| m.max(v.abs()));
    let grad_err = grads
        .iter()
        .zip(&grads32)
        .flat_map(|(a, b)| a.iter().zip(b.value().iter()).map(|(x, y)| (x - *y as f64).abs()).collect::<Vec<_>>())
        .fold(0.0f64, f64::max)
        / gmax;
    println!(
        "points loss ({activation:?}): f64 vs FD max rel err {worst:.2e} (FD spread {spread:.1e}); f32 vs f64: \
         loss rel err {loss_err:.2e}, gradient max err / max |grad| {grad_err:.2e}"
    );
    assert!(loss_err < 1e-4, "f32 loss differs from f64 by {loss_err:e}");
    assert!(grad_err < 1e-3, "f32 gradient differs from f64 by {grad_err:e} of its size");
}

#[test]
fn points_loss_relu_matches_finite_differences() {
    check_points_loss(Activation::Relu, 11);
}

#[test]
fn points_loss_softplus_matches_finite_differences() {
    check_points_loss(Activation::Softplus { beta: 10.0 }, 12);
}

/// The shipped image-training loss (`nsr_train::images::loss_var`: the radiance networks rendered by
/// `render::volume` with VolSDF's density and composited, the colour's MSE, and the inter and eikonal terms) at
/// f64 `weights`, every sample on the tape or only those `selection` keeps. With `learned_beta` the last weight is
/// VolSDF's beta parameter (`beta = |b| + 1e-4`), as `nsr_train::images::TrainedDensity` puts it on the tape.
fn image_loss(
    net: &RadianceNetwork,
    weights: &[Array2<f64>],
    batch: &ImageBatch,
    selection: Option<&Selection>,
    learned_beta: bool,
) -> (Tape<f64>, Vec<Var<f64>>, Var<f64>) {
    let tape = Tape::new();
    let vars: Vec<_> = weights.iter().map(|p| tape.var(p.clone())).collect();
    let density: Box<dyn Density<f64>> = if learned_beta {
        Box::new(VolSdf { alpha: 5.0, beta: Positive::abs_plus(&vars[vars.len() - 1], 1e-4) })
    } else {
        Box::new(DensityKind::VolSdf { alpha: 5.0, beta: 0.2 })
    };
    let gw = GeometryWeights { inter: 0.1, eikonal: 0.02 };
    let (loss, _) = images::loss_var(net, &vars, batch, selection, density.as_ref(), &gw, [0.3, 0.2, 0.1], true);
    (tape, vars, loss)
}

fn check_image_loss(selection: bool, learned_beta: bool, hash_grid: bool) {
    let mut rng = Rng(21);
    // Small networks so that every weight's central difference stays cheap: trunk 2 x 8 with a 4-wide feature,
    // colour head 1 x 6 on the feature and the view direction's encoding, softplus (smooth, so no kink).
    let cfg = RadianceConfig {
        harmonic_freqs: 2,
        trunk_layers: 2,
        trunk_width: 8,
        trunk_skips: vec![],
        feature_width: 4,
        activation: Activation::Softplus { beta: 5.0 },
        colour_layers: 1,
        colour_width: 6,
        colour_skips: vec![],
        direction_freqs: Some(1),
        normal_input: false,
        // A grid of 3 levels (2, 3 and 6 cells a side: dense, dense, hashed into 32 rows) in front of the trunk.
        hash_grid: hash_grid.then(|| HashGrid {
            levels: 3,
            features: 2,
            log2_table: 5,
            base_resolution: 2.0,
            growth: 1.8,
            bounds: [[-1.5; 3], [1.5; 3]],
        }),
    };
    // Geometric initialisation zeroes the weights that read the grid's features; the default one does not, so the
    // table's derivatives are exercised.
    let init = if hash_grid { Init::Default } else { Init::Geometric { radius: 0.6 } };
    let net = RadianceNetwork::new(cfg, init, &mut rand_pcg::Pcg64::seed_from_u64(5)).unwrap();
    let mut weights: Vec<Array2<f64>> = net.params.iter().map(|p| p.value().mapv(f64::from)).collect();
    if hash_grid {
        // Table entries of order 1 rather than instant-NGP's 1e-4, so they matter to the loss.
        weights[0] = rng.array(weights[0].dim(), -1.0, 1.0);
    }
    if learned_beta {
        weights.push(Array2::from_elem((1, 1), 0.2 - 1e-4));
    }
    let rays: Vec<Ray> = (0..3)
        .map(|k| {
            let o = Vec3::new(2.0, 0.3 * k as f32 - 0.3, 0.2);
            Ray { origin: o, dir: (Vec3::new(0.0, 0.1 * k as f32, 0.0) - o).normalize() }
        })
        .collect();
    let samples = Stratified { n: 12, near: 0.5, far: 3.5 }.centres(3);
    let colours = rng.array((3, 3), 0.0, 1.0).mapv(|v| v as f32);
    let random = rng.array((4, 3), -1.5, 1.5).mapv(|v| v as f32);
    let batch = ImageBatch { rays, colours, samples, random };
    // A selection that passes every third sample (fixed for the whole check, as a step fixes it before
    // differentiating): the kept samples' padded layout and the passed optical depths are differentiated through.
    let chosen = selection.then(|| {
        let tau = Array2::from_shape_fn(batch.samples.t.dim(), |(r, i)| if (r + i) % 3 == 0 { 1e-5 } else { 0.5 });
        Selection::from_tau(&tau, 1e-3, 0.0)
    });
    let (_tape, vars, loss) = image_loss(&net, &weights, &batch, chosen.as_ref(), learned_beta);
    let refs: Vec<&Var<f64>> = vars.iter().collect();
    let grads: Vec<_> = grad(&[&loss], &refs, false).unwrap().iter().map(|g| g.value().clone()).collect();
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for (k, g) in grads.iter().enumerate() {
        for idx in 0..g.len() {
            let (r, c) = (idx / g.ncols(), idx % g.ncols());
            let (mut plus, mut minus) = (weights.clone(), weights.clone());
            plus[k][[r, c]] += h;
            minus[k][[r, c]] -= h;
            let fd = (image_loss(&net, &plus, &batch, chosen.as_ref(), learned_beta).2.item()
                - image_loss(&net, &minus, &batch, chosen.as_ref(), learned_beta).2.item())
                / (2.0 * h);
            worst = worst.max(rel_err(g[[r, c]], fd));
        }
    }
    let n: usize = weights.iter().map(|w| w.len()).sum();
    println!(
        "image loss (selection: {selection}, learned beta: {learned_beta}, hash grid: {hash_grid}): f64 vs FD max rel err {worst:.2e} over {n} weights"
    );
    assert!(worst <= TOL, "image loss gradient max rel err {worst:e}");
}

#[test]
fn image_loss_matches_finite_differences() {
    check_image_loss(false, false, false);
}

#[test]
fn image_loss_of_selected_samples_matches_finite_differences() {
    check_image_loss(true, false, false);
}

#[test]
fn image_loss_with_a_learned_beta_matches_finite_differences() {
    check_image_loss(true, true, false);
}

/// With a hash grid in front of the trunk: the table's derivatives through the colour term and, through the
/// eikonal term, the mixed second derivative (the gradient with respect to the points, differentiated with
/// respect to the table).
#[test]
fn image_loss_with_a_hash_grid_matches_finite_differences() {
    check_image_loss(true, false, true);
}
