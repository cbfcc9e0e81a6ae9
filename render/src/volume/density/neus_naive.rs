//! NeuS's naive density (Wang et al. 2021, eq. 3 before their correction): `sigma(f) = s phi(s f)`, phi the
//! logistic density `phi(u) = e^{-u} / (1 + e^{-u})^2`.
//!
//! `phi(u) = sigmoid(u) sigmoid(-u)`, and the tape's sigmoid is evaluated without overflow on both tails, so
//! `|s f|` up to `1e9` (s = 1e6, f = 1e3) gives 0, never NaN. Across a surface crossed at angle theta the density
//! integrates to `1 / |cos theta|` (a logistic CDF difference), so a solid is never opaque after one crossing:
//! the bias the unbiased form removes.

use super::{Density, Positive};
use nsr_autodiff::{Real, Var};

/// The naive NeuS density: `tau = s phi(s f) delta`.
#[derive(Clone, Debug)]
pub struct NeusNaive<T: Real> {
    /// Logistic sharpness (`renderer.s_value`), fixed or learnable.
    pub s: Positive<T>,
}

impl<T: Real> Density<T> for NeusNaive<T> {
    fn optical_depth(&self, f: &Var<T>, delta: &Var<T>) -> Var<T> {
        let s = self.s.on(f.tape());
        let u = f.mul(&s);
        u.sigmoid().mul(&u.neg().sigmoid()).mul(&s).mul(delta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::Tape;
    use nsr_autodiff::ndarray::{Array2, array};

    #[test]
    fn matches_the_logistic_density() {
        let tape = Tape::<f64>::new();
        let f = tape.constant(array![[-2.0, -0.1, 0.0, 0.05, 3.0]]);
        let delta = tape.constant(Array2::from_elem((1, 5), 0.5));
        let s = 4.0;
        let tau = NeusNaive { s: Positive::Fixed(s) }.optical_depth(&f, &delta);
        for (k, &x) in f.value().iter().enumerate() {
            let u: f64 = s * x;
            let expect = 0.5 * s * (-u).exp() / (1.0 + (-u).exp()).powi(2);
            // Two evaluation orders of one formula on values <= 1: a few ulps.
            assert!((tau.value()[[0, k]] - expect).abs() <= 1e-15, "f = {x}");
        }
    }
}
