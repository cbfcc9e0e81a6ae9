use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = ln x` (natural log, defined for x > 0). Derivative: `dx = g / x`.
    pub fn log(&self) -> Var<T> {
        let value = map(&self.value, T::ln);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().div(&ctx.input(0)))])
    }
}
