use crate::{Real, Var};
use ndarray::{Array2, Axis, Slice};

impl<T: Real> Var<T> {
    /// Zero padding: a value `total` long along `axis` that is `self` at `start..` and 0
    /// elsewhere (the adjoint of [`Var::slice`]).
    ///
    /// Derivative: `dx = g[start..start + len]`.
    pub fn embed(&self, axis: usize, start: usize, total: usize) -> Var<T> {
        assert!(axis < 2, "axis {axis} out of range for a 2-D value");
        let len = self.value.len_of(Axis(axis));
        assert!(start + len <= total, "embed {start}+{len} exceeds {total}");
        if start == 0 && len == total {
            return self.clone();
        }
        let mut shape = self.shape();
        if axis == 0 {
            shape.0 = total;
        } else {
            shape.1 = total;
        }
        let mut value = Array2::zeros(shape);
        value.slice_axis_mut(Axis(axis), Slice::from(start..start + len)).assign(&*self.value);
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().slice(axis, start, start + len))])
    }
}
