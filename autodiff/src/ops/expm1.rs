use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = e^x - 1`, accurate for small x. Derivative: `dx = g (y + 1)`.
    pub fn expm1(&self) -> Var<T> {
        let value = map(&self.value, T::exp_m1);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().mul(&ctx.output().shift(T::one())))])
    }
}
