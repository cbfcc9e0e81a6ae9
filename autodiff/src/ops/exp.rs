use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = e^x`. Derivative: `dx = g y`.
    pub fn exp(&self) -> Var<T> {
        let value = map(&self.value, T::exp);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().mul(&ctx.output()))])
    }
}
