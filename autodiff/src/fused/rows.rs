//! Row-block primitives of the fused training step: single-threaded GEMM dispatch (the
//! caller already splits rows over the cores), views into saved row-major buffers, and the
//! elementwise passes between GEMMs.

use crate::gemm::{self, Kernel};
use ndarray::{ArrayView2, ArrayViewMut2, ShapeBuilder};
use std::ops::Range;

/// `C = A B + beta C`, then `act(C + bias)`, on the calling thread with `kernel`.
///
/// # Panics
/// If `kernel` is AVX-512 on a CPU without it, the shapes disagree, or a bias comes with a
/// nonzero `beta` on the portable path.
pub(super) fn gemm(
    kernel: Kernel,
    a: ArrayView2<'_, f32>,
    b: ArrayView2<'_, f32>,
    beta: f32,
    c: ArrayViewMut2<'_, f32>,
    bias: Option<&[f32]>,
    relu: bool,
) {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => gemm::avx512::sgemm_ex(1.0, a, b, beta, c, gemm::avx512::Epilogue { bias, relu }, false),
        _ => match bias {
            Some(bias) => {
                assert_eq!(beta, 0.0, "portable bias epilogue overwrites C");
                gemm::gemm_bias_act_portable(a, b, bias, relu, c)
            }
            None => {
                assert!(!relu, "portable ReLU needs a bias");
                gemm::sgemm_portable(1.0, a, b, beta, c)
            }
        },
    }
}

/// Rows `rows` of a row-major buffer with row stride `stride`, first `width` columns.
pub(super) fn view(buf: &[f32], stride: usize, rows: Range<usize>, width: usize) -> ArrayView2<'_, f32> {
    let n = rows.len();
    if n == 0 {
        return ArrayView2::from_shape((0, width), &[]).expect("empty");
    }
    ArrayView2::from_shape((n, width).strides((stride, 1)), &buf[rows.start * stride..rows.end * stride])
        .expect("saved buffer holds these rows")
}

/// Mutable [`view`].
pub(super) fn view_mut(buf: &mut [f32], stride: usize, rows: Range<usize>, width: usize) -> ArrayViewMut2<'_, f32> {
    let n = rows.len();
    if n == 0 {
        return ArrayViewMut2::from_shape((0, width), &mut []).expect("empty");
    }
    ArrayViewMut2::from_shape((n, width).strides((stride, 1)), &mut buf[rows.start * stride..rows.end * stride])
        .expect("saved buffer holds these rows")
}

/// The ReLU mask: `g = [h > 0] g` (h the layer's output, whose sign is its pre-activation's).
pub(super) fn mask(mut g: ArrayViewMut2<'_, f32>, h: ArrayView2<'_, f32>) {
    debug_assert_eq!(g.dim(), h.dim());
    for (mut g, h) in g.rows_mut().into_iter().zip(h.rows()) {
        let (g, h) = (g.as_slice_mut().expect("unit column stride"), h.as_slice().expect("unit column stride"));
        for (g, &h) in g.iter_mut().zip(h) {
            if h <= 0.0 || h.is_nan() {
                *g = 0.0;
            }
        }
    }
}

/// `out[i, j] = [h[i, j] > 0] s_i w_j`: the output layer's backward through the last ReLU.
pub(super) fn outer_masked(
    mut out: ArrayViewMut2<'_, f32>,
    s: impl Fn(usize) -> f32,
    w: &[f32],
    h: ArrayView2<'_, f32>,
) {
    for (i, (mut o, h)) in out.rows_mut().into_iter().zip(h.rows()).enumerate() {
        let si = s(i);
        let (o, h) = (o.as_slice_mut().expect("unit column stride"), h.as_slice().expect("unit column stride"));
        for ((o, &h), &w) in o.iter_mut().zip(h).zip(w) {
            *o = if h > 0.0 { si * w } else { 0.0 };
        }
    }
}

/// `y += alpha x`.
#[inline]
pub(super) fn axpy(y: &mut [f32], alpha: f32, x: &[f32]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += alpha * x;
    }
}

/// `acc += sum_i s_i a[i, ..]` (a weighted column sum; `s = 1` when `None`).
pub(super) fn weighted_colsum(acc: &mut [f32], a: ArrayView2<'_, f32>, s: Option<&[f32]>) {
    for (i, row) in a.rows().into_iter().enumerate() {
        axpy(acc, s.map_or(1.0, |s| s[i]), row.as_slice().expect("unit column stride"));
    }
}

/// `x . y`, in 16 independent lanes so it vectorises.
#[inline]
pub(super) fn dot(x: &[f32], y: &[f32]) -> f32 {
    const LANES: usize = 16;
    debug_assert_eq!(x.len(), y.len());
    let mut acc = [0.0f32; LANES];
    let (xc, yc) = (x.chunks_exact(LANES), y.chunks_exact(LANES));
    let tail: f32 = xc.remainder().iter().zip(yc.remainder()).map(|(a, b)| a * b).sum();
    for (a, b) in xc.zip(yc) {
        for k in 0..LANES {
            acc[k] += a[k] * b[k];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// Copies `src` into `dst` (same shape; any layout, a memcpy per row when contiguous).
pub(super) fn copy(mut dst: ArrayViewMut2<'_, f32>, src: ArrayView2<'_, f32>) {
    for (mut d, s) in dst.rows_mut().into_iter().zip(src.rows()) {
        match (d.as_slice_mut(), s.as_slice()) {
            (Some(d), Some(s)) => d.copy_from_slice(s),
            (_, _) => d.assign(&s),
        }
    }
}
