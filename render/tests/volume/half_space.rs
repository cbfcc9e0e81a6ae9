//! Half-space closed forms.
//!
//! The plane z = 0 (SDF `z`) seen from (0, 0, t0) looking down -z has `f(t) = t0 - t` along the ray: the surface at
//! depth t0. The density is a function of `x = t - t0` alone and its integral over [a, b] has a closed form:
//! VolSDF `sigma = alpha Psi_beta(x)`, `int = alpha (G(b - t0) - G(a - t0))` with `G(x) = beta/2 e^{x/beta}` for
//! x <= 0 and `x + beta/2 e^{-x/beta}` for x > 0 (continuous at 0); naive NeuS `sigma = s phi(s x)`,
//! `int = Phi(s (b - t0)) - Phi(s (a - t0))`. The renderer's optical depth is the left sum
//! `D = sum_i sigma(t_i) delta_i` over its samples, so:
//!
//! (1) first order, any samples: `|D - int_near^far sigma| <= (t_0 - near) sup_[near, t_0] sigma
//!     + sum_i delta_i osc_i`, osc_i the oscillation of sigma over sample i's interval (each interval's term of a
//!     left sum errs by at most its length times the oscillation; [near, t_0] is left out entirely);
//! (2) second order, bin centres: the centres are the midpoints of the bins, `delta = h` except `h/2` for the last,
//!     so `D` is the midpoint rule over [near, far - h] plus `sigma(t_last) h/2`, and
//!     `|D - int_near^{far-h} sigma - sigma(t_last) h/2| <= sum_bins h^3/24 sup_bin |sigma''|
//!     + sum_i (|t_i - m_i| h sup_bin |sigma'| + |delta_i - h| sigma(t_i))`, the last sum for the f32 rounding of
//!     the centres `t_i` away from the exact midpoints `m_i` (sigma'' is bounded, so the midpoint rule's remainder
//!     holds bin by bin even where sigma'' jumps).

use crate::common::*;
use nsr_autodiff::{Tape, Var};
use nsr_render::Ray;
use nsr_render::volume::{
    DensityKind, FieldOutput, RadianceField, RaySamples, SdfField, Stratified, VolumeSettings, render_batch,
    render_rays,
};
use nsr_sdf::Vec3;
use nsr_sdf::primitives::Plane;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// A test density along the perpendicular ray: value, derivative bound, second-derivative bound, antiderivative.
trait Profile {
    fn sigma(&self, x: f64) -> f64;
    /// sup |sigma'| over points at distance >= d from the surface.
    fn slope(&self, d: f64) -> f64;
    /// sup |sigma''| over points at distance >= d from the surface.
    fn curvature(&self, d: f64) -> f64;
    /// An antiderivative of sigma in x.
    fn integral(&self, x: f64) -> f64;
    /// Whether sigma increases along the ray (VolSDF) or peaks at the surface (naive NeuS).
    fn monotone(&self) -> bool;
    fn kind(&self) -> DensityKind;
}

struct VolProfile {
    alpha: f64,
    beta: f64,
}

impl Profile for VolProfile {
    fn sigma(&self, x: f64) -> f64 {
        let e = (-x.abs() / self.beta).exp();
        self.alpha * if x > 0.0 { 1.0 - 0.5 * e } else { 0.5 * e }
    }
    fn slope(&self, d: f64) -> f64 {
        self.alpha / (2.0 * self.beta) * (-d / self.beta).exp()
    }
    fn curvature(&self, d: f64) -> f64 {
        self.alpha / (2.0 * self.beta * self.beta) * (-d / self.beta).exp()
    }
    fn integral(&self, x: f64) -> f64 {
        let b = self.beta;
        self.alpha * if x <= 0.0 { 0.5 * b * (x / b).exp() } else { x + 0.5 * b * (-x / b).exp() }
    }
    fn monotone(&self) -> bool {
        true
    }
    fn kind(&self) -> DensityKind {
        DensityKind::VolSdf { alpha: self.alpha as f32, beta: self.beta as f32 }
    }
}

struct NaiveProfile {
    s: f64,
}

impl Profile for NaiveProfile {
    fn sigma(&self, x: f64) -> f64 {
        let p = logistic(self.s * x);
        self.s * p * (1.0 - p)
    }
    // |phi'| = phi |1 - 2p| <= e^{-|u|} and |phi''| = phi |(1 - 2p)^2 - 2 phi| <= e^{-|u|}.
    fn slope(&self, d: f64) -> f64 {
        self.s.powi(2) * (-self.s * d).exp()
    }
    fn curvature(&self, d: f64) -> f64 {
        self.s.powi(3) * (-self.s * d).exp()
    }
    fn integral(&self, x: f64) -> f64 {
        logistic(self.s * x)
    }
    fn monotone(&self) -> bool {
        false
    }
    fn kind(&self) -> DensityKind {
        DensityKind::NeusNaive { s: self.s as f32 }
    }
}

/// The half-space `z <= 0` as an f64 field whose geometry is the points' z (a tape op), colour black.
struct HalfSpace;

impl RadianceField<f64> for HalfSpace {
    fn eval(&self, points: &Var<f64>, _dirs: &Var<f64>) -> FieldOutput<f64> {
        FieldOutput { geometry: points.slice(1, 2, 3), colour: points.zeros((points.shape().0, 3)) }
    }
}

fn down_ray(t0: f32) -> Ray {
    Ray { origin: Vec3::new(0.0, 0.0, t0), dir: -Vec3::z() }
}

/// The optical depth `D` that the shipped f64 path gives on `samples`, read back as `-ln T_S` (transmittance with
/// a white background behind a black field is the colour).
fn optical_depth_f64(kind: DensityKind, t0: f32, samples: &RaySamples) -> f64 {
    let tape = Tape::<f64>::new();
    let out = render_batch(&tape, &HalfSpace, &kind, &[down_ray(t0)], samples, [1.0; 3]);
    let t = out.composited.transmittance.item();
    // The colour is T_S bg exactly (black field), and opacity + T_S = 1 up to rounding.
    assert_eq!(out.composited.colour.value()[[0, 0]], t);
    assert!((out.composited.opacity.item() + t - 1.0).abs() < 1e-13);
    -t.ln()
}

/// sup and inf of sigma over [a, b] (monotone, or unimodal with its peak at x = 0).
fn range_of(p: &dyn Profile, a: f64, b: f64) -> (f64, f64) {
    let (fa, fb) = (p.sigma(a), p.sigma(b));
    let hi = if !p.monotone() && a <= 0.0 && b >= 0.0 { p.sigma(0.0) } else { fa.max(fb) };
    (hi, fa.min(fb))
}

/// Bound (1) for samples `t` (depths along the ray, surface at t0).
fn first_order_bound(p: &dyn Profile, t0: f64, samples: &RaySamples) -> f64 {
    let (t, d) = (samples.t.row(0), samples.delta.row(0));
    let lead = (t[0] as f64 - NEAR as f64) * range_of(p, NEAR as f64 - t0, t[0] as f64 - t0).0;
    let body: f64 = (0..t.len())
        .map(|i| {
            let (a, b) = (t[i] as f64 - t0, (t[i] + d[i]) as f64 - t0);
            let (hi, lo) = range_of(p, a, b);
            d[i] as f64 * (hi - lo)
        })
        .sum();
    lead + body
}

/// Distance from the surface (x = 0) to the interval [a, b].
fn gap(a: f64, b: f64) -> f64 {
    if a <= 0.0 && b >= 0.0 { 0.0 } else { a.abs().min(b.abs()) }
}

/// Checks one profile and surface depth; returns the worst (error / bound) ratio seen.
fn check_half_space(p: &dyn Profile, t0: f32, n: usize, worst: &mut [f64; 3]) {
    let strat = Stratified { n, near: NEAR, far: FAR };
    let t0d = t0 as f64;
    let exact = |a: f64, b: f64| p.integral(b - t0d) - p.integral(a - t0d);
    let full = exact(NEAR as f64, FAR as f64);
    let label = format!("{:?} n={n} t0={t0}", p.kind());

    // (1) on jittered and centred samples, through the f64 training path.
    let mut rng = StdRng::seed_from_u64(11);
    for samples in [strat.centres(1), strat.jittered(1, &mut rng)] {
        let d = optical_depth_f64(p.kind(), t0, &samples);
        // f64 evaluation of <= 1024 terms of size <= alpha h: rounding below 1e-12, far under the bounds.
        let bound = first_order_bound(p, t0d, &samples) + 1e-12;
        let err = (d - full).abs();
        assert!(err <= bound, "{label}: D = {d}, closed form {full}, bound {bound}");
        if p.monotone() {
            // A left sum of an increasing function, with [near, t_0] left out, never exceeds the integral.
            assert!(d <= full + 1e-12, "{label}: left sum above the integral");
        }
        worst[0] = worst[0].max(err / bound);
    }

    // (2) on the centres: the midpoint-rule form.
    let samples = strat.centres(1);
    let d = optical_depth_f64(p.kind(), t0, &samples);
    let h = strat.bin_width() as f64;
    let (t, delta) = (samples.t.row(0), samples.delta.row(0));
    let last = t[n - 1] as f64;
    let target = exact(NEAR as f64, FAR as f64 - h) + p.sigma(last - t0d) * h / 2.0;
    let mut bound = 1e-12;
    for i in 0..n {
        let (lo, hi) = (NEAR as f64 + i as f64 * h, NEAR as f64 + (i + 1) as f64 * h);
        let dist = gap(lo - t0d, hi - t0d);
        let width = if i + 1 < n { h } else { h / 2.0 };
        if i + 1 < n {
            bound += h.powi(3) / 24.0 * p.curvature(dist);
        }
        bound += (t[i] as f64 - (lo + hi) / 2.0).abs() * h * p.slope(dist);
        bound += (delta[i] as f64 - width).abs() * p.sigma(t[i] as f64 - t0d);
    }
    let err = (d - target).abs();
    assert!(err <= bound, "{label}: midpoint form D = {d}, expected {target}, bound {bound}");
    worst[1] = worst[1].max(err / bound);

    // The f32 image path on the same centres. Its points `t0 - t` round once (<= U), which moves sigma by at most
    // a factor e^{L U} (L = sup |d ln sigma / df|: 1/beta for VolSDF, s for naive NeuS); each tau takes <= 4
    // roundings and the sums over <= n samples n more, so `|D32 - D| <= D (L U + (n + 4) EPS32)` and
    // `|T32 - T| <= T (e^{dD} - 1)` plus 8 EPS32 T for the exp and the per-group products, plus the smallest
    // normal f32 where T underflows (a product of group transmittances is below each of its factors, so a factor
    // that flushes to 0 leaves a true T below f32::MIN_POSITIVE).
    let field = SdfField::new(Plane::new(Vec3::z(), 0.0), [0.0; 3], f32::INFINITY);
    let set = VolumeSettings { background: [1.0; 3], ..settings(p.kind(), n) };
    let img = render_rays(&field, &[down_ray(t0)], &set);
    let (t32, t64) = (img.colour[0].x as f64, (-d).exp());
    let l = match p.kind() {
        DensityKind::VolSdf { beta, .. } => 1.0 / beta as f64,
        DensityKind::NeusNaive { s } => s as f64,
        _ => unreachable!(),
    };
    let dd = d * (l * U + (n as f64 + 4.0) * EPS32);
    let bound = t64 * (dd.exp_m1() + 8.0 * EPS32) + f32::MIN_POSITIVE as f64;
    assert!((t32 - t64).abs() <= bound, "{label}: f32 T {t32} vs f64 {t64}, bound {bound}");
    worst[2] = worst[2].max((t32 - t64).abs() / bound);
    // Opacity is the sum of the weights; it adds the summation's n EPS32 to the same bound.
    let o32 = img.opacity[0] as f64;
    assert!((o32 - (1.0 - t64)).abs() <= bound + (n as f64 + 8.0) * EPS32, "{label}: opacity {o32}");
}

#[test]
fn volsdf_half_space_matches_the_closed_form() {
    let mut worst = [0.0f64; 3];
    for (alpha, beta) in [(10.0, 0.05), (10.0, 0.2), (50.0, 0.01), (1.0, 1.0)] {
        for t0 in [2.7, 4.0, 5.8, 5.97] {
            for n in [128, 1024] {
                check_half_space(&VolProfile { alpha, beta }, t0, n, &mut worst);
            }
        }
    }
    eprintln!(
        "volsdf half-space: worst error / bound: first order {:.3}, midpoint {:.3}, f32 {:.3}",
        worst[0], worst[1], worst[2]
    );
}

#[test]
fn naive_neus_half_space_matches_the_closed_form() {
    let mut worst = [0.0f64; 3];
    for s in [5.0, 20.0, 100.0] {
        for t0 in [2.7, 4.0, 5.8, 5.97] {
            for n in [128, 1024] {
                check_half_space(&NaiveProfile { s }, t0, n, &mut worst);
            }
        }
    }
    // s = 1000 needs bins finer than the bump's width 1/s for the midpoint bound to say anything.
    check_half_space(&NaiveProfile { s: 1000.0 }, 4.0, 8192, &mut worst);
    eprintln!(
        "naive NeuS half-space: worst error / bound: first order {:.3}, midpoint {:.3}, f32 {:.3}",
        worst[0], worst[1], worst[2]
    );
    // The closed form itself: the naive density integrates to Phi(2 s) - Phi(-2 s) < 1 across the plane, so
    // the ray is never more than 1 - 1/e opaque however sharp s is, the bias the unbiased form removes.
    let tape = Tape::<f64>::new();
    let samples = Stratified { n: 8192, near: NEAR, far: FAR }.centres(1);
    let kind = DensityKind::NeusNaive { s: 1000.0 };
    let out = render_batch(&tape, &HalfSpace, &kind, &[down_ray(4.0)], &samples, [0.0; 3]);
    // Bound (2) above held D to within 0.01 of its target here (h s = 0.49: h^2 s^2 / 24 per unit of |phi''|).
    let opacity = out.composited.opacity.item();
    assert!((opacity - (1.0 - (-1.0f64).exp())).abs() < 0.01, "opacity {opacity}");
}
