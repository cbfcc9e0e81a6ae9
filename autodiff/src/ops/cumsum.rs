use crate::{Real, Var};
use ndarray::Axis;

impl<T: Real> Var<T> {
    /// Cumulative sum along `axis`: inclusive `y_i = sum_{j <= i} x_j`, or exclusive
    /// `y_i = sum_{j < i} x_j` (the transmittance exponent, `y_0 = 0`).
    ///
    /// Derivative: `dx_j = sum_{i >= j} g_i` (inclusive) or `sum_{i > j} g_i` (exclusive), the
    /// same cumulative sum run from the other end, see [`Var::cumsum_reverse`].
    pub fn cumsum(&self, axis: usize, exclusive: bool) -> Var<T> {
        self.cumsum_dir(axis, exclusive, false)
    }

    /// Cumulative sum from the far end: `y_i = sum_{j >= i} x_j` (or `j > i` if exclusive).
    /// Derivative: the forward cumulative sum of `g`.
    pub fn cumsum_reverse(&self, axis: usize, exclusive: bool) -> Var<T> {
        self.cumsum_dir(axis, exclusive, true)
    }

    fn cumsum_dir(&self, axis: usize, exclusive: bool, reverse: bool) -> Var<T> {
        assert!(axis < 2, "axis {axis} out of range for a 2-D value");
        let mut value = (*self.value).clone();
        for mut lane in value.lanes_mut(Axis(axis)) {
            let n = lane.len();
            let mut acc = T::zero();
            for k in 0..n {
                let i = if reverse { n - 1 - k } else { k };
                let x = lane[i];
                if exclusive {
                    lane[i] = acc;
                    acc = acc + x;
                } else {
                    acc = acc + x;
                    lane[i] = acc;
                }
            }
        }
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().cumsum_dir(axis, exclusive, !reverse))])
    }
}
