use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = -x`. Derivative: `dx = -g`.
    pub fn neg(&self) -> Var<T> {
        let value = map(&self.value, |x| -x);
        Var::from_op(&[self], value, |ctx| vec![Some(ctx.grad().neg())])
    }
}
