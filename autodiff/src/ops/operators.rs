//! `+ - * /` and unary `-` on `&Var`, with another `&Var` or a scalar.

use crate::{Real, Var};
use std::ops;

macro_rules! binop {
    ($trait:ident, $method:ident, $op:ident) => {
        impl<T: Real> ops::$trait<&Var<T>> for &Var<T> {
            type Output = Var<T>;
            fn $method(self, rhs: &Var<T>) -> Var<T> {
                Var::$op(self, rhs)
            }
        }
    };
}
binop!(Add, add, add);
binop!(Sub, sub, sub);
binop!(Mul, mul, mul);
binop!(Div, div, div);

impl<T: Real> ops::Add<T> for &Var<T> {
    type Output = Var<T>;
    fn add(self, rhs: T) -> Var<T> {
        self.shift(rhs)
    }
}

impl<T: Real> ops::Sub<T> for &Var<T> {
    type Output = Var<T>;
    fn sub(self, rhs: T) -> Var<T> {
        self.shift(-rhs)
    }
}

impl<T: Real> ops::Mul<T> for &Var<T> {
    type Output = Var<T>;
    fn mul(self, rhs: T) -> Var<T> {
        self.scale(rhs)
    }
}

impl<T: Real> ops::Div<T> for &Var<T> {
    type Output = Var<T>;
    fn div(self, rhs: T) -> Var<T> {
        self.scale(T::one() / rhs)
    }
}

impl<T: Real> ops::Neg for &Var<T> {
    type Output = Var<T>;
    fn neg(self) -> Var<T> {
        Var::neg(self)
    }
}
