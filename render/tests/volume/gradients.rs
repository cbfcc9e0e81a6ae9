//! Gradients: f64 central differences through the shipped generic code.
//!
//! Error measure (verify/tests/gradients.rs): `|a - f| / max(|a|, |f|, FLOOR)`, FLOOR = 1e-3, bar 1e-6. The
//! difference is the fourth-order central one, `(-L(x+2h) + 8 L(x+h) - 8 L(x-h) + L(x-2h)) / 12h`: truncation
//! `h^4/30 |L^(5)|`, rounding about `1.5 eps |L| / h` (eps = 1.1e-16). Every input varies L on a scale of at least
//! 0.05 (beta = 0.08, 1/s = 0.067, colours linear), so `|L^(5)| <~ |L'| / 0.05^4` and with h = 1e-4 truncation is
//! below (2e-3)^4 / 30 = 5e-13 of the gradient, and rounding, with |L| <= 10, about 2e-11: 2e-8 at the floor. (The
//! second-order difference cannot reach the bar here: its best step, 1e-6, leaves ~1e-9 absolute, 1e-6 at the
//! floor.)

use crate::common::*;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{Tape, Var, grad};
use nsr_render::Ray;
use nsr_render::volume::{
    Density, FieldOutput, Nerf, NeusNaive, NeusUnbiased, Positive, RadianceField, RaySamples, Stratified, VolSdf,
    composite, render_batch,
};
use nsr_sdf::Vec3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const FLOOR: f64 = 1e-3;
const TOL: f64 = 1e-6;
const H: f64 = 1e-4;

fn rel_err(a: f64, f: f64) -> f64 {
    (a - f).abs() / a.abs().max(f.abs()).max(FLOOR)
}

type Loss = dyn Fn(&[Var<f64>]) -> Var<f64>;

/// Max relative error of the tape's gradient of `loss` at `xs` against central differences.
fn fd_check(loss: &Loss, xs: &[Array2<f64>]) -> f64 {
    let tape = Tape::<f64>::new();
    let vars: Vec<Var<f64>> = xs.iter().map(|x| tape.var(x.clone())).collect();
    let l = loss(&vars);
    let refs: Vec<&Var<f64>> = vars.iter().collect();
    let grads = grad(&[&l], &refs, false).unwrap();
    let eval = |p: &[Array2<f64>]| {
        let tape = Tape::<f64>::new();
        let vars: Vec<Var<f64>> = p.iter().map(|x| tape.constant(x.clone())).collect();
        loss(&vars).item()
    };
    let mut worst = 0.0f64;
    for (k, g) in grads.iter().enumerate() {
        for idx in 0..g.len() {
            let (r, c) = (idx / g.shape().1, idx % g.shape().1);
            let at = |step: f64| {
                let mut p = xs.to_vec();
                p[k][[r, c]] += step;
                eval(&p)
            };
            let fd = (-at(2.0 * H) + 8.0 * at(H) - 8.0 * at(-H) + at(-2.0 * H)) / (12.0 * H);
            let a = g.value()[[r, c]];
            assert!(a.is_finite(), "non-finite gradient");
            worst = worst.max(rel_err(a, fd));
        }
    }
    worst
}

/// `sum a*colour + sum b*depth + sum c*opacity` with fixed random weights: every output in the loss.
fn weighted(out: &nsr_render::volume::Composited<f64>, seed: u64) -> Var<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut w = |shape: (usize, usize)| {
        out.colour.constant(Array2::from_shape_simple_fn(shape, || rng.random_range(-1.0..1.0)))
    };
    let (a, b, c) = (w(out.colour.shape()), w(out.depth.shape()), w(out.opacity.shape()));
    out.colour.mul(&a).sum().add(&out.depth.mul(&b).sum()).add(&out.opacity.mul(&c).sum())
}

const RAYS: usize = 3;
const PER_RAY: usize = 16;

/// Jittered depths and their deltas as f64 constants.
fn fd_samples(seed: u64) -> RaySamples {
    Stratified { n: PER_RAY, near: NEAR, far: FAR }.jittered(RAYS, &mut StdRng::seed_from_u64(seed))
}

/// Geometry values in +-[lo, hi], at least `lo` away from 0 (kinks of the piecewise forms lie at 0).
fn signed_values(seed: u64, lo: f64, hi: f64) -> Array2<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    Array2::from_shape_simple_fn((RAYS, PER_RAY), || {
        let v = rng.random_range(lo..hi);
        if rng.random::<bool>() { v } else { -v }
    })
}

fn colours(seed: u64) -> Array2<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    Array2::from_shape_simple_fn((RAYS * PER_RAY, 3), || rng.random_range(0.0..1.0))
}

/// Composite loss of inputs `[geometry, colour, raw sharpness]` through `density(raw)`.
fn composite_loss(density: impl Fn(&Var<f64>) -> Box<dyn Density<f64>> + 'static, samples: RaySamples) -> Box<Loss> {
    Box::new(move |v: &[Var<f64>]| {
        let tape = v[0].tape();
        let d = density(&v[2]);
        let tau = d.optical_depth(&v[0], &tape.constant(samples.delta.mapv(f64::from)));
        let out = composite(&tau, &v[1], &tape.constant(samples.t.mapv(f64::from)), [0.2, 0.5, 0.9], None);
        weighted(&out, 5)
    })
}

#[test]
fn gradients_of_every_density_and_the_compositor_match_finite_differences() {
    let mut report = Vec::new();
    // VolSDF with learnable beta = |b| + 1e-4, b = 0.08.
    let loss = composite_loss(|b| Box::new(VolSdf { alpha: 10.0, beta: Positive::abs_plus(b, 1e-4) }), fd_samples(1));
    let err = fd_check(&*loss, &[signed_values(2, 5e-3, 0.3), colours(3), Array2::from_elem((1, 1), 0.08)]);
    report.push(("VolSDF, learnable beta", err));

    // Naive NeuS with learnable s = |raw|, raw = 15.
    let loss = composite_loss(|s| Box::new(NeusNaive { s: Positive::abs_plus(s, 0.0) }), fd_samples(4));
    let err = fd_check(&*loss, &[signed_values(5, 5e-3, 0.3), colours(6), Array2::from_elem((1, 1), 15.0)]);
    report.push(("naive NeuS, learnable s", err));

    // Unbiased NeuS: consecutive values chosen so no interval sits on the max(0, .) kink (|tau difference| >=
    // 1e-2, while steps of up to 2h move it by at most 2 s 2h = 6e-3).
    let s = 15.0;
    let sp = |f: f64| softplus(-s * f);
    let mut geometry = signed_values(7, 5e-3, 0.3);
    let mut rng = StdRng::seed_from_u64(8);
    for r in 0..RAYS {
        for i in 1..PER_RAY {
            while (sp(geometry[[r, i]]) - sp(geometry[[r, i - 1]])).abs() < 1e-2 {
                geometry[[r, i]] = rng.random_range(-0.3..0.3);
            }
        }
    }
    let loss = composite_loss(|s| Box::new(NeusUnbiased { s: Positive::abs_plus(s, 0.0) }), fd_samples(9));
    let err = fd_check(&*loss, &[geometry, colours(10), Array2::from_elem((1, 1), s)]);
    report.push(("unbiased NeuS, learnable s", err));

    // NeRF: raw densities away from the ReLU's kink (the third input is unused and gets a zero gradient).
    let loss = composite_loss(|_| Box::new(Nerf), fd_samples(11));
    let err = fd_check(&*loss, &[signed_values(12, 0.05, 5.0), colours(13), Array2::zeros((1, 1))]);
    report.push(("NeRF", err));

    for (name, err) in &report {
        eprintln!("gradient check {name}: max rel err {err:.2e} (bar {TOL:e})");
        assert!(*err <= TOL, "{name}: max rel err {err:e}");
    }
}

/// A differentiable test field on the tape: the sphere `|p| - r` with a learnable radius, colour
/// `sigmoid(p W)` with a learnable 3x3 `W` (what a trained model does in `train`, in miniature).
struct Blob {
    radius: Var<f64>,
    w: Var<f64>,
}

impl RadianceField<f64> for Blob {
    fn eval(&self, points: &Var<f64>, _dirs: &Var<f64>) -> FieldOutput<f64> {
        FieldOutput { geometry: points.norm(1).sub(&self.radius), colour: points.matmul(&self.w).sigmoid() }
    }
}

#[test]
fn gradients_flow_from_pixels_to_field_parameters_and_beta() {
    let rays: Vec<Ray> = [(0.1, 0.2), (-0.5, 0.3), (0.7, -0.6), (0.0, 1.4)]
        .iter()
        .map(|&(x, z)| Ray { origin: Vec3::new(x, -4.0, z), dir: Vec3::y() })
        .collect();
    let samples = Stratified { n: 24, near: NEAR, far: FAR }.jittered(rays.len(), &mut StdRng::seed_from_u64(21));
    let loss = move |v: &[Var<f64>]| {
        let field = Blob { radius: v[0].clone(), w: v[1].clone() };
        let density = VolSdf { alpha: 10.0, beta: Positive::abs_plus(&v[2], 1e-4) };
        let out = render_batch(v[0].tape(), &field, &density, &rays, &samples, [0.1, 0.1, 0.1]);
        weighted(&out.composited, 22)
    };
    let w = Array2::from_shape_fn((3, 3), |(i, j)| 0.3 * (i as f64 - j as f64) + 0.1);
    // beta = 0.1: the SDF moves L on a scale of 0.1, so the bound of the section holds.
    let err = fd_check(&loss, &[Array2::from_elem((1, 1), 1.0), w, Array2::from_elem((1, 1), 0.1)]);
    eprintln!("gradient check render_batch (radius, W, beta): max rel err {err:.2e} (bar {TOL:e})");
    assert!(err <= TOL, "max rel err {err:e}");
}
