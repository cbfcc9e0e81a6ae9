use crate::{Real, Var};
use ndarray::Axis;
use std::rc::Rc;

impl<T: Real> Var<T> {
    /// Gathers rows (axis 0) or columns (axis 1) by index, repeats allowed:
    /// `y[k] = x[idx[k]]` along `axis`.
    ///
    /// Derivative: `dx[i] = sum_{k: idx[k] = i} g[k]`, a scatter-add, see [`Var::index_add`].
    pub fn index_select(&self, axis: usize, idx: &[usize]) -> Var<T> {
        assert!(axis < 2, "axis {axis} out of range for a 2-D value");
        let len = self.value.len_of(Axis(axis));
        assert!(idx.iter().all(|&i| i < len), "index out of range 0..{len}");
        let value = self.value.select(Axis(axis), idx);
        let idx: Rc<[usize]> = idx.into();
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().index_add(axis, &idx, len))])
    }
}
