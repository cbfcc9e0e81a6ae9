use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = x^2`. Derivative: `dx = 2 g x`.
    pub fn square(&self) -> Var<T> {
        let value = map(&self.value, |x| x * x);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().mul(&ctx.input(0).scale(T::from_f64(2.0))))])
    }
}
