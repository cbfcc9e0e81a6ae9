//! Row-block primitives of the fused training step: single-threaded products (the caller
//! already splits rows over the cores), views into saved row-major buffers, and the
//! elementwise passes between GEMMs.

#[cfg(target_arch = "x86_64")]
use super::kernel::Packed;
use crate::gemm::{self, Kernel};
use ndarray::{Array2, ArrayView2, ArrayViewMut2, ShapeBuilder};
use std::ops::Range;

/// What a product does to each finished tile, in this order (folded into the AVX-512
/// kernel's epilogue, separate passes on the portable path).
#[derive(Clone, Copy, Default)]
pub(super) struct Epilogue<'a> {
    /// Add the existing C (`C += A B`).
    pub accumulate: bool,
    /// Add this row (length n).
    pub bias: Option<&'a [f32]>,
    /// `max(., 0)`.
    pub relu: bool,
    /// Zero where this `m x n` array is not > 0 (a saved ReLU output; NaN counts as not).
    pub mask: Option<ArrayView2<'a, f32>>,
}

/// A weight matrix in the forms the kernels want: as is, and packed for AVX-512 (once per
/// step, not once per chunk).
pub(super) struct Operand {
    /// Row-major copy, for the portable path only.
    view: Option<Array2<f32>>,
    #[cfg(target_arch = "x86_64")]
    packed: Option<Packed>,
}

impl Operand {
    pub fn new(kernel: Kernel, b: ArrayView2<'_, f32>) -> Operand {
        #[cfg(target_arch = "x86_64")]
        if kernel == Kernel::Avx512 {
            return Operand { view: None, packed: Some(Packed::new(b)) };
        }
        let _ = kernel;
        Operand {
            view: Some(b.as_standard_layout().into_owned()),
            #[cfg(target_arch = "x86_64")]
            packed: None,
        }
    }

    fn view(&self) -> ArrayView2<'_, f32> {
        self.view.as_ref().expect("prepared for the portable kernel").view()
    }
}

/// `C = epi(A B)` on the calling thread (the caller splits rows over the cores).
///
/// # Panics
/// If shapes disagree, or `b` was not packed for an AVX-512 `kernel`.
pub(super) fn times(
    kernel: Kernel,
    a: ArrayView2<'_, f32>,
    b: &Operand,
    mut c: ArrayViewMut2<'_, f32>,
    epi: Epilogue<'_>,
) {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => super::kernel::rows_packed(a, b.packed.as_ref().expect("packed for AVX-512"), c, epi),
        _ => {
            match epi.bias {
                Some(bias) => {
                    assert!(!epi.accumulate, "portable bias epilogue overwrites C");
                    gemm::gemm_bias_act_portable(a, b.view(), bias, epi.relu, c.view_mut());
                }
                None => {
                    assert!(!epi.relu, "portable ReLU needs a bias");
                    gemm::sgemm_portable(1.0, a, b.view(), if epi.accumulate { 1.0 } else { 0.0 }, c.view_mut());
                }
            }
            if let Some(h) = epi.mask {
                mask(c, h);
            }
        }
    }
}

/// `C += P^T U` (`C = P^T U` unless `accumulate`) on the calling thread (weight gradients: P
/// is `rows x in`, U `rows x out`).
pub(super) fn at_b(
    kernel: Kernel,
    p: ArrayView2<'_, f32>,
    u: ArrayView2<'_, f32>,
    c: ArrayViewMut2<'_, f32>,
    accumulate: bool,
) {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => super::kernel::at_b(p, u, c, accumulate),
        _ => gemm::sgemm_portable(1.0, p.t(), u, if accumulate { 1.0 } else { 0.0 }, c),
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

/// Runs `$body` compiled for AVX-512 when the CPU has it (the crate's baseline is SSE2, where
/// LLVM turns these loops into scalar conditional stores), else as is.
macro_rules! simd {
    ($(#[$meta:meta])* $name:ident ( $($arg:ident : $ty:ty),* ) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        pub(super) fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx2,fma")]
                unsafe fn wide($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has the features `wide` was compiled for.
                    return unsafe { wide($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

simd! {
    /// The ReLU mask: `g = [h > 0] g` (h the layer's output, whose sign is its pre-activation's;
    /// NaN counts as inactive, as in the GEMM epilogue).
    mask(g: ArrayViewMut2<'_, f32>, h: ArrayView2<'_, f32>) {
        let mut g = g;
        debug_assert_eq!(g.dim(), h.dim());
        for (mut g, h) in g.rows_mut().into_iter().zip(h.rows()) {
            let (g, h) = (g.as_slice_mut().expect("unit column stride"), h.as_slice().expect("unit column stride"));
            for (g, &h) in g.iter_mut().zip(h) {
                *g = if h > 0.0 { *g } else { 0.0 };
            }
        }
    }
}

simd! {
    /// `out[i, j] = [h[i, j] > 0] s_i w_j`: the output layer's backward through the last ReLU
    /// (`s = 1` when `None`).
    outer_masked(out: ArrayViewMut2<'_, f32>, s: Option<&[f32]>, w: &[f32], h: ArrayView2<'_, f32>) {
        let mut out = out;
        for (i, (mut o, h)) in out.rows_mut().into_iter().zip(h.rows()).enumerate() {
            let si = s.map_or(1.0, |s| s[i]);
            let (o, h) = (o.as_slice_mut().expect("unit column stride"), h.as_slice().expect("unit column stride"));
            for ((o, &h), &w) in o.iter_mut().zip(h).zip(w) {
                *o = if h > 0.0 { si * w } else { 0.0 };
            }
        }
    }
}

simd! {
    /// `g[i, ..] += s_i a[i, ..]` (same shapes, unit column strides).
    add_scaled_rows(g: ArrayViewMut2<'_, f32>, s: &[f32], a: ArrayView2<'_, f32>) {
        let mut g = g;
        for ((mut g, a), &si) in g.rows_mut().into_iter().zip(a.rows()).zip(s) {
            let (g, a) = (g.as_slice_mut().expect("unit column stride"), a.as_slice().expect("unit column stride"));
            for (g, &a) in g.iter_mut().zip(a) {
                *g += si * a;
            }
        }
    }
}

simd! {
    /// `acc += sum_i s_i a[i, ..]` (a weighted column sum; `s = 1` when `None`).
    weighted_colsum(acc: &mut [f32], a: ArrayView2<'_, f32>, s: Option<&[f32]>) {
        for (i, row) in a.rows().into_iter().enumerate() {
            let si = s.map_or(1.0, |s| s[i]);
            for (y, &x) in acc.iter_mut().zip(row.as_slice().expect("unit column stride")) {
                *y += si * x;
            }
        }
    }
}

simd! {
    /// `d_i = a[i, ..] . w + b`, in 16 independent lanes per row so it vectorises.
    matvec(d: &mut [f32], a: ArrayView2<'_, f32>, w: &[f32], b: f32) {
        const LANES: usize = 16;
        for (d, row) in d.iter_mut().zip(a.rows()) {
            let x = row.as_slice().expect("unit column stride");
            let mut acc = [0.0f32; LANES];
            let (xc, wc) = (x.chunks_exact(LANES), w.chunks_exact(LANES));
            let tail: f32 = xc.remainder().iter().zip(wc.remainder()).map(|(a, b)| a * b).sum();
            for (a, w) in xc.zip(wc) {
                for k in 0..LANES {
                    acc[k] += a[k] * w[k];
                }
            }
            *d = acc.iter().sum::<f32>() + tail + b;
        }
    }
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
