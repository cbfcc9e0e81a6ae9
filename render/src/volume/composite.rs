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
    composite_partial(tau, colour, t, background, normals, None)
}

/// The optical depth of the samples of each ray that [`composite_partial`] is not given (left out as
/// negligible): light is still attenuated by it, though it adds no colour.
pub struct Passed<'a, T: Real> {
    /// `R x S`: the left-out optical depth before each given sample.
    pub before: &'a Var<T>,
    /// `R x 1`: all of it, the last given sample's included (what lies in front of the background).
    pub total: &'a Var<T>,
}

/// [`composite`] of some of each ray's samples: `passed` (when given) is the optical depth of the others, so
/// `T_i = exp(-sum_{j<i} tau_j - before_i)` and `T_S = exp(-sum tau - total)`. With every left-out sample's
/// `tau` below `eps`, the weights differ from compositing all samples by at most their number times `eps`.
pub fn composite_partial<T: Real>(
    tau: &Var<T>,
    colour: &Var<T>,
    t: &Var<T>,
    background: [T; 3],
    normals: Option<&Var<T>>,
    passed: Option<Passed<'_, T>>,
) -> Composited<T> {
    let (r, s) = tau.shape();
    assert_eq!(t.shape(), (r, s), "composite: depths must be R x S like tau");
    assert_eq!(colour.shape(), (r * s, 3), "composite: colours must be (R S) x 3");
    let (mut before, mut total) = (tau.cumsum(1, true), tau.sum_axis(1));
    if let Some(p) = passed {
        assert_eq!((p.before.shape(), p.total.shape()), ((r, s), (r, 1)), "composite: passed depths' shapes");
        (before, total) = (before.add(p.before), total.add(p.total));
    }
    let transmitted = before.neg().exp();
    let alpha = tau.neg().expm1().neg();
    let weights = transmitted.mul(&alpha);
    let transmittance = total.neg().exp();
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
    fn passing_over_samples_attenuates_as_compositing_them_with_no_colour() {
        // Three samples, the middle one left out: compositing the outer two with its optical depth passed equals
        // compositing all three with the middle one's weight dropped.
        let tape = Tape::<f64>::new();
        let tau = tape.constant(array![[0.3, 0.2, 0.5]]);
        let colour = tape.constant(array![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        let t = tape.constant(array![[1.0, 2.0, 3.0]]);
        let full = composite(&tau, &colour, &t, [0.5; 3], None);
        let outer = tape.constant(array![[0.3, 0.5]]);
        let outer_colour = tape.constant(array![[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        let (before, total) = (tape.constant(array![[0.0, 0.2]]), tape.constant(array![[0.2]]));
        let part = composite_partial(
            &outer,
            &outer_colour,
            &tape.constant(array![[1.0, 3.0]]),
            [0.5; 3],
            None,
            Some(Passed { before: &before, total: &total }),
        );
        let w = full.weights.value();
        let expected = [w[[0, 0]], w[[0, 2]]];
        for (a, b) in part.weights.value().iter().zip(expected) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
        let red_blue = |c: &Array2<f64>| [c[[0, 0]], c[[0, 2]]];
        let bg = 0.5 * full.transmittance.item();
        assert_eq!(part.transmittance.item(), full.transmittance.item());
        let (p, f) = (red_blue(part.colour.value()), red_blue(full.colour.value()));
        assert!((p[0] - f[0]).abs() < 1e-15 && (p[1] - f[1]).abs() < 1e-15);
        assert!((part.colour.value()[[0, 1]] - bg).abs() < 1e-15, "no green: the middle sample is only passed");
    }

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
