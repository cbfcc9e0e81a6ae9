use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = sin x`. Derivative: `dx = g cos x`.
    pub fn sin(&self) -> Var<T> {
        let value = map(&self.value, T::sin);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().mul(&ctx.input(0).cos()))])
    }
}
