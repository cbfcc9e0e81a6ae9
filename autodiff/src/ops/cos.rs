use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = cos x`. Derivative: `dx = -g sin x`.
    pub fn cos(&self) -> Var<T> {
        let value = map(&self.value, T::cos);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().mul(&ctx.input(0).sin()).neg())])
    }
}
