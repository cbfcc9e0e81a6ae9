//! The fallback for CPUs without AVX2 + FMA (and for `f64`): ndarray's `general_mat_mul`
//! (matrixmultiply, one thread), then one pass for the epilogue.

use super::{Epilogue, Packed};
use crate::Real;
use ndarray::{ArrayView2, ArrayViewMut2, linalg::general_mat_mul};

/// `C = epi(alpha A B)`.
pub(super) fn gemm(
    alpha: f32,
    a: ArrayView2<'_, f32>,
    b: ArrayView2<'_, f32>,
    mut c: ArrayViewMut2<'_, f32>,
    epi: Epilogue<'_>,
) {
    epi.check(a.nrows(), b.ncols());
    let _g = crate::ftz::FtzGuard::new();
    general_mat_mul(alpha, &a, &b, if epi.accumulate { 1.0 } else { 0.0 }, &mut c);
    epi.pointwise(c);
}

/// [`gemm`] against a row-major [`Packed`] copy.
pub(super) fn rows_packed(a: ArrayView2<'_, f32>, b: &Packed, c: ArrayViewMut2<'_, f32>, epi: Epilogue<'_>) {
    gemm(1.0, a, b.row_major(), c, epi)
}

/// `C = act(A B + bias)` for any [`Real`]: GEMM, then one pass for bias and activation.
pub(super) fn gemm_bias_act<T: Real>(
    a: ArrayView2<'_, T>,
    b: ArrayView2<'_, T>,
    bias: &[T],
    relu: bool,
    mut c: ArrayViewMut2<'_, T>,
) {
    T::gemm(T::one(), a, b, T::zero(), c.view_mut());
    let _g = crate::ftz::FtzGuard::new();
    for mut row in c.rows_mut() {
        for (v, &b) in row.iter_mut().zip(bias) {
            let x = *v + b;
            // NaN maps to 0 as in the SIMD epilogues (maxps returns its second operand).
            *v = if relu && x.partial_cmp(&T::zero()) != Some(std::cmp::Ordering::Greater) { T::zero() } else { x };
        }
    }
}
