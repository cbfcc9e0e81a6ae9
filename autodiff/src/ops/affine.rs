use super::map;
use crate::{Real, Var};

impl<T: Real> Var<T> {
    /// `y = scale x + shift` with constant scalars (covers scaling, shifting and `1 - x`).
    ///
    /// Derivative: `dx = scale g`.
    pub fn affine(&self, scale: T, shift: T) -> Var<T> {
        let value = map(&self.value, |x| scale * x + shift);
        Var::from_op(&[self], value, move |ctx| vec![Some(ctx.grad().affine(scale, T::zero()))])
    }

    /// `y = s x` for a constant scalar `s`.
    pub fn scale(&self, s: T) -> Var<T> {
        self.affine(s, T::zero())
    }

    /// `y = x + c` for a constant scalar `c`.
    pub fn shift(&self, c: T) -> Var<T> {
        self.affine(T::one(), c)
    }
}
