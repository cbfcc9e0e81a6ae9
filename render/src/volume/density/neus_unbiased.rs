//! NeuS's unbiased opacity (Wang et al. 2021, eq. 13) in optical-depth form.
//!
//! NeuS defines the opacity of the interval between consecutive samples `i` and `i + 1` from the logistic CDF
//! `Phi(u) = sigmoid(u)` of the sharpened SDF: `alpha_i = clip((Phi(s f_i) - Phi(s f_{i+1})) / Phi(s f_i), 0, 1)`.
//! With `ln Phi(u) = -softplus(-u)` that is `1 - exp(softplus(-s f_i) - softplus(-s f_{i+1}))` clipped, i.e. an
//! optical depth `tau_i = max(0, softplus(-s f_{i+1}) - softplus(-s f_i))` with `alpha_i = 1 - e^{-tau_i}`, so the
//! shared compositor applies unchanged. The softplus form never divides by a CDF that underflows (NeuS adds
//! 1e-5 to both sides for that; its "cdf is nan" failures come from there) and stays finite for every finite
//! `s f`: softplus is evaluated as `max(z, 0) + ln1p(e^{-|z|})`.
//!
//! Conventions: sample `i` stands for the interval `[t_i, t_{i+1}]` (its colour and depth are taken at `t_i`,
//! which is where [`Stratified`](crate::volume::Stratified)'s `delta_i = t_{i+1} - t_i` puts it too), and the last
//! sample of a ray, having no next sample, gets `tau = 0`: the stretch `[t_last, far]` contributes nothing. NeuS
//! itself evaluates the SDF at interval midpoints and extrapolates half a step each way with the (annealed) cosine;
//! using the samples themselves needs no gradient of the field and no extra evaluations. `delta` is unused.

use super::{Density, Positive};
use nsr_autodiff::{Real, Var};

/// The unbiased NeuS density, as `tau_i = max(0, softplus(-s f_{i+1}) - softplus(-s f_i))`, 0 at the last sample.
#[derive(Clone, Debug)]
pub struct NeusUnbiased<T: Real> {
    /// Logistic sharpness (`renderer.s_value`), fixed or learnable.
    pub s: Positive<T>,
}

impl<T: Real> Density<T> for NeusUnbiased<T> {
    fn optical_depth(&self, f: &Var<T>, _delta: &Var<T>) -> Var<T> {
        let n = f.shape().1;
        if n < 2 {
            return f.zeros(f.shape());
        }
        let s = self.s.on(f.tape());
        let sp = f.mul(&s).neg().softplus(T::one());
        sp.slice(1, 1, n).sub(&sp.slice(1, 0, n - 1)).relu().embed(1, 0, n)
    }

    fn lookahead(&self) -> usize {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::Tape;
    use nsr_autodiff::ndarray::{Array2, array};

    fn logistic(u: f64) -> f64 {
        1.0 / (1.0 + (-u).exp())
    }

    #[test]
    fn optical_depth_form_equals_the_clipped_cdf_ratio() {
        let tape = Tape::<f64>::new();
        // Decreasing (alpha > 0), increasing (clipped to 0), through 0 and flat stretches.
        let f = tape.constant(array![
            [0.9, 0.4, 0.05, 0.0, -0.1, -0.1, 0.2, -0.6],
            [2.0, 1.0, -1.0, -2.0, -1.0, 0.5, 0.3, 0.1]
        ]);
        let delta = tape.constant(Array2::zeros((2, 8)));
        for s in [0.5, 3.0, 20.0] {
            let tau = NeusUnbiased { s: Positive::Fixed(s) }.optical_depth(&f, &delta);
            for r in 0..2 {
                for i in 0..7 {
                    let (p, q) = (logistic(s * f.value()[[r, i]]), logistic(s * f.value()[[r, i + 1]]));
                    let alpha = ((p - q) / p).clamp(0.0, 1.0);
                    let from_tau = -(-tau.value()[[r, i]]).exp_m1();
                    // Each CDF has a relative error of a few ulps, so where alpha > 0 (q < p) the ratio's
                    // absolute error is a few ulps; the softplus difference is as accurate relative to its
                    // operands (<= 40 here), so 1e-12 leaves a wide margin over both.
                    assert!((alpha - from_tau).abs() <= 1e-12, "s {s} ray {r} sample {i}: {alpha} vs {from_tau}");
                }
                assert_eq!(tau.value()[[r, 7]], 0.0, "the last sample has no interval");
            }
        }
    }
}
