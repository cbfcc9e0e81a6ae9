//! Stability at extreme sharpness and geometry values.

use crate::common::*;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{Real, Tape, Var, grad};
use nsr_render::volume::{
    Density, DensityKind, Nerf, NeusNaive, NeusUnbiased, Positive, Stratified, VolSdf, composite,
};

/// Every value and gradient of `density(raw)` + compositor finite (and tau, weights >= 0) at geometry values
/// spanning +-1e3 with exact zeros, in type `T`.
/// Makes a density from a (learnable) sharpness variable.
type MakeDensity<T> = dyn Fn(&Var<T>) -> Box<dyn Density<T>>;

fn assert_stable<T: Real>(name: &str, raw: f64, density: &MakeDensity<T>) {
    // Rays: a sweep from 1e3 to -1e3 through exact 0, a tiny-value cluster around 0, all zeros, constant 1e3,
    // constant -1e3, and a sweep back up.
    let per_ray = 64;
    let rows: Vec<Vec<f64>> = vec![
        (0..per_ray).map(|i| 1e3 - 2e3 * i as f64 / 63.0).map(|v| if v.abs() < 1e-9 { 0.0 } else { v }).collect(),
        (0..per_ray).map(|i| [1e-7, 0.0, -1e-7, 1e-3, -1e-3, 0.0, 1e-30, -5e-6][i % 8]).collect(),
        vec![0.0; per_ray],
        vec![1e3; per_ray],
        vec![-1e3; per_ray],
        (0..per_ray).map(|i| -1e3 + 2e3 * (i as f64 / 63.0).powi(3)).collect(),
    ];
    let r = rows.len();
    let geometry = Array2::from_shape_fn((r, per_ray), |(i, j)| T::from_f64(rows[i][j]));
    let samples = Stratified { n: per_ray, near: NEAR, far: FAR }.centres(r);
    let tape = Tape::<T>::new();
    let f = tape.var(geometry);
    let colour = tape.var(Array2::from_elem((r * per_ray, 3), T::from_f64(0.5)));
    let raw = tape.var(Array2::from_elem((1, 1), T::from_f64(raw)));
    let d = density(&raw);
    let tau = d.optical_depth(&f, &tape.constant(samples.delta.mapv(|v| T::from_f64(v as f64))));
    let out = composite(&tau, &colour, &tape.constant(samples.t.mapv(|v| T::from_f64(v as f64))), [T::one(); 3], None);
    let finite = |a: &Array2<T>| a.iter().all(|v| v.to_f64().is_finite());
    let nonneg = |a: &Array2<T>| a.iter().all(|v| v.to_f64() >= 0.0);
    assert!(finite(tau.value()) && nonneg(tau.value()), "{name}: tau {}", tau.value());
    assert!(finite(out.weights.value()) && nonneg(out.weights.value()), "{name}: weights");
    for (what, v) in [("colour", &out.colour), ("depth", &out.depth), ("opacity", &out.opacity)] {
        assert!(finite(v.value()), "{name}: {what} {}", v.value());
    }
    // Opacity stays in [0, 1] up to the rounding of a sum of <= 64 weights.
    assert!(out.opacity.value().iter().all(|o| o.to_f64() <= 1.0 + 70.0 * EPS32), "{name}: opacity above 1");
    let l = weighted_t(&out);
    let gs = grad(&[&l], &[&f, &colour, &raw], false).unwrap();
    for (what, g) in ["geometry", "colour", "sharpness"].iter().zip(&gs) {
        assert!(finite(g.value()), "{name}: d/d{what} {}", g.value());
    }
}

/// `sum colour + sum depth + sum opacity`, in any `T`.
fn weighted_t<T: Real>(out: &nsr_render::volume::Composited<T>) -> Var<T> {
    out.colour.sum().add(&out.depth.sum()).add(&out.opacity.sum())
}

fn stable_in<T: Real>() {
    for beta in [1e-5, 1e-6] {
        assert_stable::<T>(&format!("VolSDF beta {beta}"), beta, &|b| {
            Box::new(VolSdf { alpha: T::from_f64(10.0), beta: Positive::abs_plus(b, T::zero()) })
        });
    }
    for s in [1e5, 1e6] {
        assert_stable::<T>(&format!("naive NeuS s {s}"), s, &|v| {
            Box::new(NeusNaive { s: Positive::abs_plus(v, T::zero()) })
        });
        assert_stable::<T>(&format!("unbiased NeuS s {s}"), s, &|v| {
            Box::new(NeusUnbiased { s: Positive::abs_plus(v, T::zero()) })
        });
    }
    assert_stable::<T>("NeRF", 0.0, &|_| Box::new(Nerf));
}

#[test]
fn extreme_sharpness_and_geometry_give_no_nan_or_inf_in_f32_and_f64() {
    stable_in::<f32>();
    stable_in::<f64>();
}

#[test]
fn extreme_sharpness_renders_finite_images() {
    let bs: Vec<f32> = (0..24).map(|k| k as f32 * 0.07).collect();
    for kind in [
        DensityKind::VolSdf { alpha: 10.0, beta: 1e-6 },
        DensityKind::NeusNaive { s: 1e6 },
        DensityKind::NeusUnbiased { s: 1e6 },
    ] {
        let out = sphere_rays(kind, &bs);
        let all = out.colour.iter().flat_map(|c| c.iter().copied()).chain(out.depth.iter().copied());
        assert!(all.chain(out.opacity.iter().copied()).all(f32::is_finite), "{kind:?}");
    }
}
