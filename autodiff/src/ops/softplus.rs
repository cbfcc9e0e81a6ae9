use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// Softplus with sharpness `beta > 0`: `y = ln(1 + e^(beta x)) / beta`, a smooth ReLU that
    /// approaches it as beta grows. Evaluated as `max(z, 0) + ln1p(e^-|z|)` (z = beta x), which
    /// never overflows.
    ///
    /// Derivative: `dx = g sigmoid(beta x)`; second derivative `beta s (1 - s)` follows from
    /// [`Var::sigmoid`].
    pub fn softplus(&self, beta: T) -> Var<T> {
        assert!(beta > T::zero(), "softplus needs beta > 0");
        let value = map(&self.value, move |x| {
            let z = beta * x;
            (z.max(T::zero()) + (-z.abs()).exp().ln_1p()) / beta
        });
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().mul(&ctx.input(0).scale(beta).sigmoid()))])
    }
}
