use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = x^T`, stored row-major. Derivative: `dx = g^T`.
    pub fn t(&self) -> Var<T> {
        let value = self.value.t().as_standard_layout().into_owned();
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().t())])
    }
}
