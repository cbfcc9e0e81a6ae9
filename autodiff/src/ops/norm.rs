use crate::{Real, Var};
use ndarray::{Array2, Axis};

/// Lengths below this are treated as this in the derivative's denominator, so the gradient at
/// the origin is 0 instead of 0/0. It only changes results for vectors shorter than 1e-20.
const NORM_FLOOR: f64 = 1e-20;

impl<T: Real> Var<T> {
    /// Euclidean length along `axis`, keeping it with length 1: `n = sqrt(sum x^2)`
    /// (axis 1 of `N x 3` gives the `N x 1` lengths of the rows).
    ///
    /// Derivative: `dx = g x / n` (0 where `n = 0`).
    pub fn norm(&self, axis: usize) -> Var<T> {
        assert!(axis < 2, "axis {axis} out of range for a 2-D value");
        let value = self.value.map_axis(Axis(axis), |lane| lane.iter().fold(T::zero(), |s, &v| s + v * v).sqrt());
        let value: Array2<T> = value.insert_axis(Axis(axis));
        Var::from_op(&[self], value, |ctx| {
            let n = ctx.output();
            let safe = n.maximum(&ctx.tape.scalar(T::from_f64(NORM_FLOOR)));
            vec![Some(ctx.input(0).mul(&ctx.grad().div(&safe)))]
        })
    }
}
