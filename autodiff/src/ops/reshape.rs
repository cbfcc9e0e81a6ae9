use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// The same elements in row-major order with a new shape.
    ///
    /// Derivative: `dx = reshape(g, shape(x))`.
    pub fn reshape(&self, shape: (usize, usize)) -> Var<T> {
        let from = self.shape();
        assert_eq!(from.0 * from.1, shape.0 * shape.1, "cannot reshape {from:?} to {shape:?}");
        if from == shape {
            return self.clone();
        }
        let value = self.value.as_standard_layout().into_owned().into_shape_with_order(shape).expect("sizes checked");
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().reshape(from))])
    }
}
