use crate::{Real, Var};
use ndarray::{Axis, Slice};

impl<T: Real> Var<T> {
    /// Rows (axis 0) or columns (axis 1) `start..end`. Returns `self` for the full range.
    ///
    /// Derivative: `g` placed back at `start..end` in zeros, see [`Var::embed`].
    pub fn slice(&self, axis: usize, start: usize, end: usize) -> Var<T> {
        assert!(axis < 2, "axis {axis} out of range for a 2-D value");
        let total = self.value.len_of(Axis(axis));
        assert!(start <= end && end <= total, "slice {start}..{end} out of 0..{total}");
        if start == 0 && end == total {
            return self.clone();
        }
        let value = self.value.slice_axis(Axis(axis), Slice::from(start..end)).to_owned();
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().embed(axis, start, total))])
    }
}
