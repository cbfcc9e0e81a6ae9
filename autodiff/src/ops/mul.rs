use super::zip_map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// Broadcasting product `y = a * b` (elementwise).
    ///
    /// Derivative: `da = sum_to(g b, shape(a))`, `db = sum_to(g a, shape(b))`.
    pub fn mul(&self, other: &Var<T>) -> Var<T> {
        let value = zip_map(&self.value, &other.value, |a, b| a * b);
        let (sa, sb) = (self.shape(), other.shape());
        Var::from_op(&[self, other], value, move |ctx| {
            let g = ctx.grad();
            vec![
                ctx.needs(0).then(|| g.mul(&ctx.input(1)).sum_to(sa)),
                ctx.needs(1).then(|| g.mul(&ctx.input(0)).sum_to(sb)),
            ]
        })
    }
}
