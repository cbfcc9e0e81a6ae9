use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// Logistic `y = 1 / (1 + e^-x)`, evaluated without overflow for large |x|.
    ///
    /// Derivative: `dx = g y (1 - y)`.
    pub fn sigmoid(&self) -> Var<T> {
        let value = map(&self.value, sigmoid);
        Var::from_op(&[self], value, |ctx| {
            let y = ctx.output();
            vec![Some(ctx.grad().mul(&y.sub(&y.square())))]
        })
    }
}

/// Scalar logistic, stable on both tails.
#[inline]
pub(crate) fn sigmoid<T: Real>(x: T) -> T {
    if x >= T::zero() {
        T::one() / (T::one() + (-x).exp())
    } else {
        let e = x.exp();
        e / (T::one() + e)
    }
}
