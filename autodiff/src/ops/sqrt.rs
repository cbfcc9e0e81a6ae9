use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = sqrt x` (x >= 0). Derivative: `dx = g / (2 y)`, infinite at 0 as in calculus; use
    /// [`Var::norm`] for lengths, which is safe at the origin.
    pub fn sqrt(&self) -> Var<T> {
        let value = map(&self.value, T::sqrt);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().div(&ctx.output().scale(T::from_f64(2.0))))])
    }
}
