use super::zip_map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// The ReLU backward product `y = g [x > 0]` in one pass (`self` is g, same shape as x;
    /// x may be the ReLU's input or output, whose signs agree).
    ///
    /// Derivative: linear in g with a constant mask, so `dg = dy [x > 0]` and `dx = 0`.
    pub fn relu_grad(&self, x: &Var<T>) -> Var<T> {
        assert_eq!(self.shape(), x.shape(), "relu_grad: g and x must have one shape");
        let value = zip_map(&self.value, &x.value, |g, x| if x > T::zero() { g } else { T::zero() });
        Var::from_op(&[self, x], value, |ctx| vec![Some(ctx.grad().relu_grad(&ctx.input(1))), None])
    }
}
