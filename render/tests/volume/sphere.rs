//! The unit sphere in the sharp limit, through the f32 image path.
//!
//! Rays `(b, -4, 0) + t (0, 1, 0)` with impact parameter b: for b < 1 they enter at `t_hit = 4 - c`,
//! `c = sqrt(1 - b^2)` = the cosine of the incidence angle, and leave at `4 + c`; `f(t) = sqrt(b^2 + (4 - t)^2) - 1`
//! is convex, so it lies above its tangent at the entry, `f(t) >= c (t_hit - t)`, and, on [t_hit, 4], below the
//! chord to the closest approach, `f(t) <= -(1 - b)(t - t_hit) / c`. Bin centres `t_i = 2 + (i + 1/2) h`, h = 1/32.
//! The expected depth `X` (weights normalised by the opacity) is bounded on each side through
//! `E[(X - t_hit)^+] <= sum_{t_j > t_hit} T_j (t_j - t_hit)` and `E[(t_hit - X)^+]` likewise, and a sample's normal
//! `p/|p|` is within `2 |t - t_hit|` of the hit normal (`||p| - 1| <= |p - p_hit|`), so the composited normal over
//! the opacity is within `2 E|X - t_hit|` of it.

use crate::common::*;
use nsr_render::volume::{DensityKind, SdfField, render_rays};
use nsr_sdf::Vec3;
use nsr_sdf::primitives::Sphere;

/// Checks depth and normal of a through-ray against one-sided bounds `(below, above)` on `E[(t_hit - X)^+]`,
/// `E[(X - t_hit)^+]` (unnormalised); returns the worst error / bound.
fn check_hit(out: &nsr_render::volume::VolumeRays, k: usize, b: f64, below: f64, above: f64, label: &str) -> f64 {
    let c = (1.0 - b * b).sqrt();
    let t_hit = 4.0 - c;
    let opacity = out.opacity[k] as f64;
    // f32 sums of <= 136 weighted depths <= 6: (n + 8) EPS32 6 absolute.
    let rounding = 136.0 * EPS32 * 6.0;
    let depth = out.depth[k] as f64 / opacity;
    let err = depth - t_hit;
    let bound = if err >= 0.0 { above } else { below } / opacity + rounding;
    assert!(err.abs() <= bound, "{label} b={b}: depth {depth} vs t_hit {t_hit}, bound {bound}");
    let n = out.normal.as_ref().unwrap()[k] / opacity as f32;
    let n_hit = Vec3::new(b as f32, -c as f32, 0.0);
    let n_err = (n - n_hit).norm() as f64;
    let n_bound = 2.0 * (below + above) / opacity + 3.0 * rounding;
    assert!(n_err <= n_bound, "{label} b={b}: normal {n:?} vs {n_hit:?}, bound {n_bound}");
    (err.abs() / bound).max(n_err / n_bound)
}

#[test]
fn volsdf_sphere_becomes_a_sharp_opaque_surface_as_beta_shrinks() {
    let h = 1.0 / 32.0;
    let through = [0.0f32, 0.3, 0.6, 0.8, 0.9];
    let (mut worst_opacity, mut worst_hit) = (0.0f64, 0.0f64);
    for beta in [1e-2f64, 1e-3] {
        // VolSDF's own alpha = 1 / beta, so that sigma -> the indicator of the solid times 1/beta: opaque.
        let alpha = 1.0 / beta;
        let kind = DensityKind::VolSdf { alpha: alpha as f32, beta: beta as f32 };
        let misses = [1.0 + 20.0 * beta as f32, 1.0 + 50.0 * beta as f32, 1.5];
        let out = sphere_rays(kind, &[&through[..], &misses[..]].concat());
        let label = format!("beta {beta}");
        for (k, &b) in through.iter().enumerate() {
            let (b, c) = (b as f64, (1.0 - (b as f64).powi(2)).sqrt());
            // Opacity: every centre inside (by more than f32 rounding) has sigma >= alpha/2 and delta = h.
            let inside = (0..128).filter(|&i| ((2.0 + (i as f64 + 0.5) * h) - 4.0).abs() < c - 1e-4).count();
            let d_low = 0.5 * alpha * h * inside as f64;
            let bound = (-d_low).exp() + 136.0 * EPS32;
            let gap = 1.0 - out.opacity[k] as f64;
            assert!(gap.abs() <= bound, "{label} b={b}: opacity {} (bound {bound})", out.opacity[k]);
            worst_opacity = worst_opacity.max(gap.abs() / bound);
            // Depth: before the hit, samples more than d = 25 beta / c ahead of it have f >= 25 beta and
            // tau <= alpha/2 h e^-25, together over 128 samples at most 2.8e-8 weight, each short by <= 2.
            let d = 25.0 * beta / c;
            let below = d + 2.0 * 128.0 * 0.5 * alpha * h * (-25.0f64).exp();
            // After it, the first sample past the hit is within h, and each further one inside multiplies T by
            // q = e^{-h alpha / 2} or less: sum_m (m + 1) h q^m = h / (1 - q)^2; past the exit, T <= q^inside.
            let q = (-0.5 * alpha * h).exp();
            let above = h / (1.0 - q).powi(2) + FAR as f64 * q.powi(inside as i32);
            worst_hit = worst_hit.max(check_hit(&out, k, b, below, above, &label));
        }
        for (k, &b) in misses.iter().enumerate() {
            let k = k + through.len();
            // f >= m = b - 1 everywhere on the ray: D <= (far - near) alpha/2 e^{-m/beta}, up to the f32 rounding
            // of f (<= 4 U, a factor e^{4U/beta} < 1.001 on sigma).
            let bound = 1.001 * 4.0 * 0.5 * alpha * (-(b as f64 - 1.0) / beta).exp() + 1e-30;
            assert!((out.opacity[k] as f64) <= bound, "{label} b={b}: opacity {} > {bound}", out.opacity[k]);
            worst_opacity = worst_opacity.max(out.opacity[k] as f64 / bound);
        }
    }
    eprintln!("volsdf sphere: worst error / bound: opacity {worst_opacity:.3}, depth/normal {worst_hit:.3}");
}

#[test]
fn unbiased_neus_sphere_becomes_a_sharp_opaque_surface_as_s_grows() {
    let h = 1.0 / 32.0;
    let through = [0.0f32, 0.3, 0.6];
    let (mut worst_opacity, mut worst_hit) = (0.0f64, 0.0f64);
    for s in [1e2f64, 1e3] {
        let kind = DensityKind::NeusUnbiased { s: s as f32 };
        let misses = [1.0 + (20.0 / s) as f32, 1.5];
        let out = sphere_rays(kind, &[&through[..], &misses[..]].concat());
        let label = format!("s {s}");
        for (k, &b) in through.iter().enumerate() {
            let (b, c) = (b as f64, (1.0 - (b as f64).powi(2)).sqrt());
            let f = |t: f64| (b * b + (4.0 - t).powi(2)).sqrt() - 1.0;
            // Opacity: on the descending run the taus telescope, D >= softplus(-s f_min) - softplus(-s f_0), with
            // the sample nearest the closest approach h/2 from it (t = 4 lies midway between two centres).
            let f_min = (b * b + h * h / 4.0).sqrt() - 1.0;
            let d_low = softplus(-s * f_min) - softplus(-s * f(2.0 + h / 2.0));
            let bound = (-d_low).exp() + 136.0 * EPS32;
            let gap = 1.0 - out.opacity[k] as f64;
            assert!(gap.abs() <= bound, "{label} b={b}: opacity {} (bound {bound})", out.opacity[k]);
            worst_opacity = worst_opacity.max(gap.abs() / bound);
            // Depth below: intervals starting more than h + d before the hit end where f >= c d; their taus
            // telescope to <= softplus(-s c d) <= e^{-s c d} = e^-20 (d = 20 / (s c)); their samples are short by <= 2.
            let d = 20.0 / (s * c);
            let below = h + d + 2.0 * (-20.0f64).exp();
            // Above: up to t = 4, T_j = Phi(s f_j) / Phi(s f_0) <= 2 e^{s f_j} <= 2 q^m for the m-th sample past the
            // first one after the hit (chord bound, q = e^{-s (1 - b) h / c}): h (1 + 2 sum_{m>=1} (m+1) q^m);
            // past t = 4, T <= 2 e^{s f_min} with depth excess <= 2.
            let q = (-s * (1.0 - b) * h / c).exp();
            let above = h * (1.0 + 2.0 * (1.0 / (1.0 - q).powi(2) - 1.0)) + 4.0 * (s * f_min).exp();
            worst_hit = worst_hit.max(check_hit(&out, k, b, below, above, &label));
        }
        for (k, &b) in misses.iter().enumerate() {
            let k = k + through.len();
            // One descending run with f >= m = b - 1: D <= softplus(-s m); f32 rounding of f moves s f by <= 4 U s.
            let bound = softplus(-s * (b as f64 - 1.0) + 4.0 * U * s) + 1e-30;
            assert!((out.opacity[k] as f64) <= bound, "{label} b={b}: opacity {} > {bound}", out.opacity[k]);
            worst_opacity = worst_opacity.max(out.opacity[k] as f64 / bound);
        }
    }
    eprintln!("unbiased NeuS sphere: worst error / bound: opacity {worst_opacity:.3}, depth/normal {worst_hit:.3}");
}

/// Through the centre (b = 0) of a sphere with a sharp front (beta 1e-4) and density alpha inside, the weights
/// fall off as a geometric sequence, `w_i ~ q^i` at `t_i = t_0 + i h` (`q = e^{-alpha h}`) for the `2 / h` samples
/// inside, so their depths spread as that truncated discrete exponential's do (about `1 / alpha`). A ray that misses
/// has no weight and spread 0.
#[test]
fn the_spread_of_a_sharp_solid_is_the_exponential_falloff_of_its_density() {
    let n = 4000;
    let h = (FAR - NEAR) as f64 / n as f64;
    for alpha in [5.0f64, 20.0, 100.0] {
        let kind = DensityKind::VolSdf { alpha: alpha as f32, beta: 1e-4 };
        let margin = kind.margin(1e-9, FAR - NEAR).unwrap();
        let field = SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [1.0; 3], margin);
        let out = render_rays(&field, &parallel_rays(&[0.0, 1.5]), &settings(kind, n));
        let q = (-alpha * h).exp();
        let inside = (2.0 / h).round() as i32;
        let [w, wi, wi2] = (0..inside).fold([0.0f64; 3], |[a, b, c], i| {
            let v = q.powi(i);
            [a + v, b + v * i as f64, c + v * (i as f64).powi(2)]
        });
        let expect = h * (wi2 / w - (wi / w).powi(2)).sqrt();
        // Tolerance: each weight carries the f32 rounding of up to ~2000 transmittance products (2000 EPS32 =
        // 2.4e-4 relative), and the two samples within 5 beta of the surface are off the geometric sequence by
        // e^-5 / 2 of the first weight (a 3e-5 share of the variance): 3e-4 of the spread covers both.
        let got = out.spread[0] as f64;
        assert!((got / expect - 1.0).abs() <= 3e-4, "alpha {alpha}: spread {got} vs {expect}");
        assert_eq!(out.spread[1], 0.0, "a miss has no spread");
    }
}
