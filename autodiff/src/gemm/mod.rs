//! Matrix multiply kernels behind [`crate::Real::gemm`].
//!
//! `f32` (all real work) runs on our AVX-512 kernel ([`avx512`]) when the CPU has AVX-512F,
//! detected once at run time, and on ndarray's portable GEMM otherwise; `f64` (gradient checks)
//! always takes the portable path. Set `NSR_GEMM=portable` to force the fallback.

#[cfg(target_arch = "x86_64")]
pub mod avx512;

use ndarray::{Array2, ArrayView2, ArrayViewMut2, linalg::general_mat_mul};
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

/// A fresh `act(A B + bias)` in `f32`; the AVX-512 kernel writes every element, so the
/// output is never zero-filled first (a 2 MiB memset per layer otherwise).
pub fn sproduct(a: ArrayView2<'_, f32>, b: ArrayView2<'_, f32>, bias: Option<&[f32]>, relu: bool) -> Array2<f32> {
    let (m, n) = (a.nrows(), b.ncols());
    match kernel() {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 if a.ncols() == b.nrows() && a.ncols() > 0 => {
            let mut c = Array2::<f32>::uninit((m, n));
            // SAFETY: MaybeUninit<f32> has f32's layout; with beta = 0, k > 0 and a row-major C
            // the kernel stores every element of C and never reads it.
            let view = unsafe { ArrayViewMut2::from_shape_ptr((m, n), c.as_mut_ptr() as *mut f32) };
            avx512::sgemm_ex(1.0, a, b, 0.0, view, avx512::Epilogue { bias, relu }, true);
            // SAFETY: fully written above.
            unsafe { c.assume_init() }
        }
        _ => {
            let mut c = Array2::zeros((m, n));
            match bias {
                Some(bias) => gemm_bias_act_portable(a, b, bias, relu, c.view_mut()),
                None => sgemm_portable(1.0, a, b, 0.0, c.view_mut()),
            }
            c
        }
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
            // NaN maps to 0 as in the AVX-512 epilogue (max_ps returns its second operand).
            *v = if relu && x.partial_cmp(&T::zero()) != Some(std::cmp::Ordering::Greater) { T::zero() } else { x };
        }
    }
}

/// `C = alpha A B + beta C` in `f64`.
pub fn dgemm(alpha: f64, a: ArrayView2<'_, f64>, b: ArrayView2<'_, f64>, beta: f64, mut c: ArrayViewMut2<'_, f64>) {
    general_mat_mul(alpha, &a, &b, beta, &mut c);
}
