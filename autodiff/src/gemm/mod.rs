//! Matrix multiply kernels behind [`crate::Real::gemm`].
//!
//! `f32` (all real work) runs on our AVX-512 kernel ([`avx512`]) when the CPU has AVX-512F,
//! detected once at run time, and on ndarray's portable GEMM otherwise; `f64` (gradient checks)
//! always takes the portable path. Set `NSR_GEMM=portable` to force the fallback.

#[cfg(target_arch = "x86_64")]
pub mod avx512;

use ndarray::{ArrayView2, ArrayViewMut2, linalg::general_mat_mul};
use std::sync::OnceLock;

/// Which kernel `f32` matrix multiplies use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Our AVX-512 kernel, multi-threaded.
    Avx512,
    /// ndarray's (matrixmultiply) portable kernel, one thread.
    Portable,
}

/// The kernel chosen for this process.
pub fn kernel() -> Kernel {
    static CHOICE: OnceLock<Kernel> = OnceLock::new();
    *CHOICE.get_or_init(|| {
        let forced = std::env::var("NSR_GEMM").is_ok_and(|v| v == "portable");
        #[cfg(target_arch = "x86_64")]
        if !forced && avx512::available() {
            return Kernel::Avx512;
        }
        let _ = forced;
        Kernel::Portable
    })
}

/// `C = alpha A B + beta C` in `f32`.
pub fn sgemm(alpha: f32, a: ArrayView2<'_, f32>, b: ArrayView2<'_, f32>, beta: f32, c: ArrayViewMut2<'_, f32>) {
    match kernel() {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => avx512::sgemm(alpha, a, b, beta, c),
        _ => sgemm_portable(alpha, a, b, beta, c),
    }
}

/// The portable `f32` path, for comparison and for CPUs without AVX-512.
pub fn sgemm_portable(
    alpha: f32,
    a: ArrayView2<'_, f32>,
    b: ArrayView2<'_, f32>,
    beta: f32,
    mut c: ArrayViewMut2<'_, f32>,
) {
    let _g = crate::ftz::FtzGuard::new();
    general_mat_mul(alpha, &a, &b, beta, &mut c);
}

/// `C = act(A B + bias)` in `f32`, the epilogue fused into the kernel where it can be.
pub fn sgemm_bias_act(
    a: ArrayView2<'_, f32>,
    b: ArrayView2<'_, f32>,
    bias: &[f32],
    relu: bool,
    c: ArrayViewMut2<'_, f32>,
) {
    match kernel() {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => avx512::sgemm_ex(1.0, a, b, 0.0, c, avx512::Epilogue { bias: Some(bias), relu }, true),
        _ => gemm_bias_act_portable(a, b, bias, relu, c),
    }
}

/// Portable `C = act(A B + bias)`: GEMM, then one pass for bias and activation.
pub fn gemm_bias_act_portable<T: crate::Real>(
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
            *v = if relu && !(x > T::zero()) { T::zero() } else { x };
        }
    }
}

/// `C = alpha A B + beta C` in `f64`.
pub fn dgemm(alpha: f64, a: ArrayView2<'_, f64>, b: ArrayView2<'_, f64>, beta: f64, mut c: ArrayViewMut2<'_, f64>) {
    general_mat_mul(alpha, &a, &b, beta, &mut c);
}
