//! The scalar types a tape can carry: `f32` for work, `f64` for gradient checks.

use crate::Var;
use ndarray::{Array2, ArrayView2, ArrayViewMut2, LinalgScalar, ScalarOperand};
use std::fmt::{Debug, Display};

/// A floating-point element type. Only `f32` and `f64` implement it; the methods are the
/// handful of elementary functions the ops need, so no external numeric trait is pulled in,
/// and the hooks where `f32` takes its own kernels (GEMM, the fused ReLU MLP) while `f64`
/// keeps the generic path.
pub trait Real:
    LinalgScalar + ScalarOperand + Send + Sync + Debug + Display + PartialOrd + Default + std::ops::Neg<Output = Self>
{
    /// Converts from `f64` (rounding for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Converts to `f64` exactly.
    fn to_f64(self) -> f64;
    /// `e^x`.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// `e^x - 1`, accurate near 0.
    fn exp_m1(self) -> Self;
    /// `ln(1 + x)`, accurate near 0.
    fn ln_1p(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Larger of the two (NaN-ignoring like `f32::max`).
    fn max(self, other: Self) -> Self;
    /// Smaller of the two.
    fn min(self, other: Self) -> Self;
    /// `C = alpha * op(A) op(B) + beta * C`, the GEMM every matmul goes through.
    fn gemm(alpha: Self, a: ArrayView2<'_, Self>, b: ArrayView2<'_, Self>, beta: Self, c: ArrayViewMut2<'_, Self>);
    /// `C = act(A B + bias)` (act = ReLU or identity), fused into the GEMM where possible.
    fn gemm_bias_act(
        a: ArrayView2<'_, Self>,
        b: ArrayView2<'_, Self>,
        bias: &[Self],
        relu: bool,
        c: ArrayViewMut2<'_, Self>,
    );
    /// A fresh `A B` (then `+ bias`, ReLU), skipping the zero fill when the kernel overwrites.
    fn product(a: ArrayView2<'_, Self>, b: ArrayView2<'_, Self>, bias: Option<&[Self]>, relu: bool) -> Array2<Self> {
        let mut c = Array2::zeros((a.nrows(), b.ncols()));
        match bias {
            Some(bias) => Self::gemm_bias_act(a, b, bias, relu, c.view_mut()),
            None => Self::gemm(Self::one(), a, b, Self::zero(), c.view_mut()),
        }
        c
    }
    /// A ReLU MLP on the tape ([`crate::relu_mlp`]): op by op ([`crate::ops::relu_mlp_ops`]) by
    /// default; `f32` records one op on the packed kernels ([`crate::ops::relu_mlp_fused`]).
    fn relu_mlp(x: &Var<Self>, params: &[Var<Self>], skips: &[usize]) -> Var<Self> {
        crate::ops::relu_mlp_ops(x, params, skips)
    }
}

macro_rules! impl_real {
    ($t:ty, $gemm:path, $gemm_bias:path $(, { $($extra:tt)* })?) => {
        impl_real!(@impl $t, $gemm, $gemm_bias, { $($($extra)*)? });
    };
    (@unary $t:ty, $($f:ident),*) => {$(
        #[inline(always)]
        fn $f(self) -> Self {
            <$t>::$f(self)
        }
    )*};
    (@binary $t:ty, $($f:ident),*) => {$(
        #[inline(always)]
        fn $f(self, other: Self) -> Self {
            <$t>::$f(self, other)
        }
    )*};
    (@impl $t:ty, $gemm:path, $gemm_bias:path, { $($extra:tt)* }) => {
        impl Real for $t {
            #[inline(always)]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            impl_real!(@unary $t, exp, ln, exp_m1, ln_1p, sin, cos, sqrt, abs);
            impl_real!(@binary $t, max, min);
            fn gemm(
                alpha: Self,
                a: ArrayView2<'_, Self>,
                b: ArrayView2<'_, Self>,
                beta: Self,
                c: ArrayViewMut2<'_, Self>,
            ) {
                $gemm(alpha, a, b, beta, c)
            }
            fn gemm_bias_act(
                a: ArrayView2<'_, Self>,
                b: ArrayView2<'_, Self>,
                bias: &[Self],
                relu: bool,
                c: ArrayViewMut2<'_, Self>,
            ) {
                $gemm_bias(a, b, bias, relu, c)
            }
            $($extra)*
        }
    };
}

impl_real!(f32, crate::gemm::sgemm, crate::gemm::sgemm_bias_act, {
    fn product(a: ArrayView2<'_, Self>, b: ArrayView2<'_, Self>, bias: Option<&[Self]>, relu: bool) -> Array2<Self> {
        crate::gemm::sproduct(a, b, bias, relu)
    }
    fn relu_mlp(x: &Var<Self>, params: &[Var<Self>], skips: &[usize]) -> Var<Self> {
        crate::ops::relu_mlp_fused(crate::gemm::kernel(), x, params, skips)
    }
});
impl_real!(f64, crate::gemm::dgemm, crate::gemm::gemm_bias_act_portable::<f64>);
