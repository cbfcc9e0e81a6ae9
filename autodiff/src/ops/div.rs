use super::zip_map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// Broadcasting quotient `y = a / b`.
    ///
    /// Derivative: `da = sum_to(g / b, shape(a))`, `db = -sum_to(g y / b, shape(b))`.
    pub fn div(&self, other: &Var<T>) -> Var<T> {
        let value = zip_map(&self.value, &other.value, |a, b| a / b);
        let (sa, sb) = (self.shape(), other.shape());
        Var::from_op(&[self, other], value, move |ctx| {
            let g = ctx.grad();
            let b = ctx.input(1);
            vec![
                ctx.needs(0).then(|| g.div(&b).sum_to(sa)),
                ctx.needs(1).then(|| g.mul(&ctx.output()).div(&b).sum_to(sb).neg()),
            ]
        })
    }
}
