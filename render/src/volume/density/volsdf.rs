//! VolSDF's density (Yariv et al. 2021, with the course's `alpha` in place of `1 / beta`):
//! `sigma(f) = alpha Psi_beta(-f)`, Psi_beta the CDF of a zero-mean Laplace distribution of scale `beta`:
//! `0.5 e^{-f/beta}` outside (`f > 0`), `1 - 0.5 e^{f/beta}` inside (`f <= 0`).
//!
//! Both branches are evaluated from the one exponential `e = exp(-|f| / beta)`, whose argument is never positive:
//! it cannot overflow for any `beta > 0` and simply underflows to 0 far from the surface, and `sigma = alpha e / 2`
//! outside keeps full relative precision in the tail (the form `0.5 + 0.5 sign(f) expm1(-|f|/beta)` used by
//! lioryariv/volsdf is as safe from overflow but cancels to 0 there). `-|f|` is built as `min(f, -f)`, whose
//! derivative at `f = 0` is that of the inside branch, so `d sigma / d f = -alpha e / (2 beta)` holds at 0 too
//! (`|f|` would give the subgradient 0 there).

use super::{Density, Positive};
use nsr_autodiff::{Real, Var, where_};

/// VolSDF's Laplace-CDF density: `tau = alpha Psi_beta(-f) delta`.
#[derive(Clone, Debug)]
pub struct VolSdf<T: Real> {
    /// Density deep inside the surface (the course's `renderer.alpha`; VolSDF itself uses `1 / beta`).
    pub alpha: T,
    /// Laplace scale (`renderer.beta`), fixed or learnable (`Positive::abs_plus(b, beta_min)`).
    pub beta: Positive<T>,
}

impl<T: Real> Density<T> for VolSdf<T> {
    fn optical_depth(&self, f: &Var<T>, delta: &Var<T>) -> Var<T> {
        let beta = self.beta.on(f.tape());
        let e = f.minimum(&f.neg()).div(&beta).exp();
        let outside = f.value().mapv(|v| v > T::zero());
        let half = T::from_f64(0.5);
        let psi = where_(&outside, &e.scale(half), &e.affine(-half, T::one()));
        psi.mul(delta).scale(self.alpha)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::ndarray::{Array2, array};
    use nsr_autodiff::{Tape, grad};

    /// The SPEC's two-branch formula, evaluated directly in f64 where it cannot overflow.
    fn spec_sigma(f: f64, alpha: f64, beta: f64) -> f64 {
        if f > 0.0 { alpha * 0.5 * (-f / beta).exp() } else { alpha * (1.0 - 0.5 * (f / beta).exp()) }
    }

    #[test]
    fn matches_the_spec_formula_and_its_derivative_at_zero() {
        let tape = Tape::<f64>::new();
        let f = tape.var(array![[-0.3, -0.01, 0.0, 0.02, 0.4]]);
        let delta = tape.constant(Array2::from_elem((1, 5), 0.25));
        let (alpha, beta) = (10.0, 0.05);
        let d = VolSdf { alpha, beta: Positive::Fixed(beta) };
        let tau = d.optical_depth(&f, &delta);
        for (k, &x) in f.value().iter().enumerate() {
            // Same formula, two evaluation orders: agreement to a few ulps of values <= 2.5.
            assert!((tau.value()[[0, k]] - 0.25 * spec_sigma(x, alpha, beta)).abs() <= 1e-15, "f = {x}");
        }
        let [g] = grad(&[&tau.sum()], &[&f], false).unwrap().try_into().unwrap();
        // d sigma/df = -alpha/(2 beta) e^{-|f|/beta} on both sides, continuous at 0 where it is -alpha/(2 beta).
        for (k, &x) in f.value().iter().enumerate() {
            let expect = -0.25 * alpha / (2.0 * beta) * (-x.abs() / beta).exp();
            assert!((g.value()[[0, k]] - expect).abs() <= 1e-12 * expect.abs(), "f = {x}");
        }
    }

    #[test]
    fn tiny_beta_keeps_the_tail_and_stays_finite() {
        let tape = Tape::<f32>::new();
        let f = tape.constant(array![[-1e3, -1e-6, 0.0, 1e-6, 1e-5, 1e3]]);
        let delta = tape.constant(Array2::from_elem((1, 6), 0.03));
        let tau = VolSdf { alpha: 10.0, beta: Positive::Fixed(1e-6f32) }.optical_depth(&f, &delta);
        let t = tau.value();
        assert!(t.iter().all(|v| v.is_finite() && *v >= 0.0), "{t}");
        // At f = beta the tail is alpha/2 e^-1 delta; the expm1 form would give the same, but at f = 10 beta it
        // would round 0.5 + 0.5 expm1(-10) with an absolute error of 3e-8, here the relative error is an ulp.
        assert!((t[[0, 3]] / (0.15 * (-1.0f32).exp()) - 1.0).abs() < 1e-6);
        assert!((t[[0, 4]] / (0.15 * (-10.0f32).exp()) - 1.0).abs() < 1e-5);
        // Deep inside: alpha delta = 0.3, after two f32 roundings (delta, then alpha): within 2 ulps of 0.3.
        assert!((t[[0, 0]] - 0.3).abs() <= 2.0 * f32::EPSILON * 0.3);
        assert_eq!(t[[0, 5]], 0.0);
    }
}
