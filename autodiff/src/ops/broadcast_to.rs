use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// Repeats axes of length 1 up to `shape` (numpy broadcasting, materialised). Returns
    /// `self` when the shapes agree.
    ///
    /// Derivative: `dx = sum_to(g, shape(x))`.
    pub fn broadcast_to(&self, shape: (usize, usize)) -> Var<T> {
        let from = self.shape();
        if from == shape {
            return self.clone();
        }
        let value = self.value.broadcast(shape).unwrap_or_else(|| panic!("cannot broadcast {from:?} to {shape:?}"));
        Var::from_op(&[self], value.to_owned(), move |ctx| vec![Some(ctx.grad().sum_to(from))])
    }
}
