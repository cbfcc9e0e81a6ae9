//! The one compositor: per-sample optical depths and colours to a pixel, for every density.
//!
//! For a ray with samples `i = 0 .. S` (optical depths `tau_i >= 0` from a [`Density`](super::Density)):
//!
//! - `alpha_i = 1 - e^{-tau_i}`, evaluated as `-expm1(-tau_i)`, exact for the tiny `tau` of empty space where
//!   `1 - exp` would round to 0 and lose the gradient;
//! - `T_i = exp(-sum_{j<i} tau_j)`, the transmittance up to sample `i`, from an exclusive cumulative sum (a sum
//!   of non-negative terms and one `exp` of a non-positive number: never overflows, never divides, unlike the
//!   running product of `1 - alpha`, which NeRF code guards with `+ 1e-10`);
//! - `w_i = T_i alpha_i`; `opacity = sum_i w_i`; the transmittance past the last sample
//!   `T_S = exp(-sum_i tau_i)` (`= 1 - opacity` up to rounding, but never negative);
//! - colour `sum_i w_i c_i + T_S bg`, depth `sum_i w_i t_i`, normal `sum_i w_i n_i` (when per-sample normals are
//!   given).
//!
//! Depth and normal are not normalised by the opacity: the background's share enters them as depth 0 and the
//! zero normal (the course's convention), so they are smooth where the opacity vanishes; divide by `opacity`
//! where it is large for the expected depth of what was hit. All of it is tape ops, so the training loss
//! differentiates through it; the image renderer runs the same function with recording off.

use nsr_autodiff::{Real, Var, concat};

/// What compositing a batch of `R` rays gives, as tape variables.
#[derive(Clone, Debug)]
pub struct Composited<T: Real> {
    /// `R x 3`: `sum w c + T_S bg`.
    pub colour: Var<T>,
    /// `R x 1`: `sum w t` (unnormalised, see the module docs).
    pub depth: Var<T>,
    /// `R x 1`: `sum w`.
    pub opacity: Var<T>,
    /// `R x 1`: `T_S = exp(-sum tau)`, the background's weight.
    pub transmittance: Var<T>,
    /// `R x S`: `w_i`.
    pub weights: Var<T>,
    /// `R x 3`: `sum w n`, when per-sample normals were given.
    pub normal: Option<Var<T>>,
}

/// Composites `R` rays of `S` samples: `tau` and `t` are `R x S`; `colour` (and `normals`) are `R S x 3`, ray
/// after ray (row `r S + i` is sample `i` of ray `r`), as a field evaluated at the flattened samples returns them.
pub fn composite<T: Real>(
    tau: &Var<T>,
    colour: &Var<T>,
    t: &Var<T>,
    background: [T; 3],
    normals: Option<&Var<T>>,
) -> Composited<T> {
    let (r, s) = tau.shape();
    assert_eq!(t.shape(), (r, s), "composite: depths must be R x S like tau");
    assert_eq!(colour.shape(), (r * s, 3), "composite: colours must be (R S) x 3");
    let transmitted = tau.cumsum(1, true).neg().exp();
    let alpha = tau.neg().expm1().neg();
    let weights = transmitted.mul(&alpha);
    let transmittance = tau.sum_axis(1).neg().exp();
    let bg = tau.constant(nsr_autodiff::ndarray::Array2::from_shape_fn((1, 3), |(_, c)| background[c]));
    Composited {
        colour: ray_sum(&weights, colour).add(&transmittance.mul(&bg)),
        depth: weights.mul(t).sum_axis(1),
        opacity: weights.sum_axis(1),
        normal: normals.map(|n| {
            assert_eq!(n.shape(), (r * s, 3), "composite: normals must be (R S) x 3");
            ray_sum(&weights, n)
        }),
        transmittance,
        weights,
    }
}

/// `sum_i w[r, i] v[r S + i, :]` for every ray `r`: `R x C` from weights `R x S` and per-sample values
/// `R S x C`, one channel at a time (each channel's samples reshaped to `R x S`).
fn ray_sum<T: Real>(w: &Var<T>, v: &Var<T>) -> Var<T> {
    let shape = w.shape();
    let channels: Vec<Var<T>> =
        (0..v.shape().1).map(|c| v.slice(1, c, c + 1).reshape(shape).mul(w).sum_axis(1)).collect();
    concat(&channels.iter().collect::<Vec<_>>(), 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::Tape;
    use nsr_autodiff::ndarray::{Array2, array};

    #[test]
    fn two_samples_by_hand() {
        // tau = (ln 2, ln 2): alpha = 1/2 each, T = (1, 1/2), w = (1/2, 1/4), T_S = 1/4.
        let tape = Tape::<f64>::new();
        let l2 = std::f64::consts::LN_2;
        let tau = tape.constant(array![[l2, l2]]);
        let colour = tape.constant(array![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        let t = tape.constant(array![[2.0, 3.0]]);
        let out = composite(&tau, &colour, &t, [0.0, 0.0, 1.0], Some(&colour));
        let close = |a: &Array2<f64>, b: &Array2<f64>| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15);
        assert!(close(out.weights.value(), &array![[0.5, 0.25]]));
        assert!(close(out.colour.value(), &array![[0.5, 0.25, 0.25]]));
        assert!(close(out.depth.value(), &array![[1.75]]));
        assert!(close(out.opacity.value(), &array![[0.75]]));
        assert!(close(out.transmittance.value(), &array![[0.25]]));
        assert!(close(out.normal.unwrap().value(), &array![[0.5, 0.25, 0.0]]));
    }
}
