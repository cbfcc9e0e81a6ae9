use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = max(x, 0)`. Derivative: `dx = g [x > 0]` ([`Var::relu_grad`]); the mask is
    /// constant, so the second derivative is zero (away from the kink at 0).
    pub fn relu(&self) -> Var<T> {
        let value = map(&self.value, |x| if x > T::zero() { x } else { T::zero() });
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().relu_grad(&ctx.output()))])
    }
}
