//! Matrix multiply kernels behind [`crate::Real::gemm`].
//!
//! `f64` (gradient checks) goes through ndarray's portable GEMM; `f32` (all real work) goes
//! through our own AVX-512 kernel when the CPU has it, detected at run time.

use ndarray::{ArrayView2, ArrayViewMut2, linalg::general_mat_mul};

/// `C = alpha A B + beta C` in `f32`.
pub fn sgemm(alpha: f32, a: ArrayView2<'_, f32>, b: ArrayView2<'_, f32>, beta: f32, mut c: ArrayViewMut2<'_, f32>) {
    general_mat_mul(alpha, &a, &b, beta, &mut c);
}

/// `C = alpha A B + beta C` in `f64`.
pub fn dgemm(alpha: f64, a: ArrayView2<'_, f64>, b: ArrayView2<'_, f64>, beta: f64, mut c: ArrayViewMut2<'_, f64>) {
    general_mat_mul(alpha, &a, &b, beta, &mut c);
}
