use super::{map, mask};
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = min(max(x, lo), hi)`. Derivative: `dx = g [lo <= x <= hi]` (a constant mask).
    pub fn clamp(&self, lo: T, hi: T) -> Var<T> {
        assert!(lo <= hi, "clamp needs lo <= hi");
        let value = map(&self.value, move |x| x.max(lo).min(hi));
        Var::from_op(&[self], value, move |ctx| {
            let m = mask(ctx.input(0).value(), move |v| v >= lo && v <= hi);
            vec![Some(ctx.grad().mul(&ctx.tape.constant(m)))]
        })
    }
}
