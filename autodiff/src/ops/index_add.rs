use crate::{Real, Var};
use ndarray::{Array2, Axis};
use std::rc::Rc;

impl<T: Real> Var<T> {
    /// Scatter-add: a value `len` long along `axis`, zero except `y[idx[k]] += x[k]` (the adjoint
    /// of [`Var::index_select`]).
    ///
    /// Derivative: `dx[k] = g[idx[k]]`.
    pub fn index_add(&self, axis: usize, idx: &[usize], len: usize) -> Var<T> {
        assert!(axis < 2, "axis {axis} out of range for a 2-D value");
        assert_eq!(idx.len(), self.value.len_of(Axis(axis)), "one index per slice along the axis");
        assert!(idx.iter().all(|&i| i < len), "index out of range 0..{len}");
        let mut shape = self.shape();
        if axis == 0 {
            shape.0 = len;
        } else {
            shape.1 = len;
        }
        let mut value = Array2::zeros(shape);
        for (k, &i) in idx.iter().enumerate() {
            let dst = value.index_axis_mut(Axis(axis), i);
            ndarray::Zip::from(dst).and(self.value.index_axis(Axis(axis), k)).for_each(|d, &s| *d = *d + s);
        }
        let idx: Rc<[usize]> = idx.into();
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().index_select(axis, &idx))])
    }
}
