use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = |x|`. Derivative: `dx = g sign(x)`, with sign(0) = 0 (the subgradient torch uses).
    /// The sign is a constant: the second derivative is zero away from 0.
    pub fn abs(&self) -> Var<T> {
        let value = map(&self.value, T::abs);
        Var::from_op(&[self], value, |ctx| {
            let x = ctx.input(0);
            let sign = map(x.value(), |v| {
                if v > T::zero() {
                    T::one()
                } else if v < T::zero() {
                    -T::one()
                } else {
                    T::zero()
                }
            });
            vec![Some(ctx.grad().mul(&x.constant(sign)))]
        })
    }
}
