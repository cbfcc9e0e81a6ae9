use super::{map, mask};
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = max(x, 0)`. Derivative: `dx = g [x > 0]`; the mask is a constant, so the second
    /// derivative is zero (away from the kink at 0).
    pub fn relu(&self) -> Var<T> {
        let value = map(&self.value, |x| if x > T::zero() { x } else { T::zero() });
        Var::from_op(&[self], value, |ctx| {
            let m = mask(ctx.input(0).value(), |v| v > T::zero());
            vec![Some(ctx.grad().mul(&ctx.tape.constant(m)))]
        })
    }
}
