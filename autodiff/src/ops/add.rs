use super::zip_map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// Broadcasting sum `y = a + b` (a bias row, a per-ray column, a scalar).
    ///
    /// Derivative: `da = sum_to(g, shape(a))`, `db = sum_to(g, shape(b))`, the sums undoing the
    /// broadcast.
    pub fn add(&self, other: &Var<T>) -> Var<T> {
        let value = zip_map(&self.value, &other.value, |a, b| a + b);
        let (sa, sb) = (self.shape(), other.shape());
        Var::from_op(&[self, other], value, move |ctx| {
            let g = ctx.grad();
            vec![ctx.needs(0).then(|| g.sum_to(sa)), ctx.needs(1).then(|| g.sum_to(sb))]
        })
    }
}
