//! What the fused schedules do between GEMMs: views into their saved row-major buffers, and
//! the elementwise passes (ReLU masks, scaled sums), compiled for the instruction set of the
//! schedule's GEMM kernel.

use crate::gemm::Kernel;
use ndarray::{ArrayView2, ArrayViewMut2, ShapeBuilder};
use std::ops::Range;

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

/// Defines `$name(kernel, args..)`: `$body` compiled for the instruction set of `kernel`
/// (AVX-512 or AVX2 + FMA; the crate's baseline is SSE2, where LLVM turns these loops into
/// scalar conditional stores), or as is for the portable kernel. The same code in every
/// version, so all give the same bits (no FMA contraction in Rust).
macro_rules! simd {
    ($(#[$meta:meta])* $name:ident ( $($arg:ident : $ty:ty),* ) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        pub(super) fn $name(kernel: Kernel, $($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx2,fma")]
                unsafe fn zmm($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn ymm($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                debug_assert!(kernel.available(), "{kernel} kernel on a CPU without it");
                match kernel {
                    // SAFETY: the schedules run only kernels the CPU has (they assert it).
                    Kernel::Avx512 => return unsafe { zmm($($arg),*) },
                    // SAFETY: as above.
                    Kernel::Avx2 => return unsafe { ymm($($arg),*) },
                    Kernel::Portable => {}
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            let _ = kernel;
            body($($arg),*)
        }
    };
}

simd! {
    /// `out[i, j] = [h[i, j] > 0] w_j`: the output layer's backward through the last ReLU.
    outer_masked(out: ArrayViewMut2<'_, f32>, w: &[f32], h: ArrayView2<'_, f32>) {
        let mut out = out;
        for (mut o, h) in out.rows_mut().into_iter().zip(h.rows()) {
            let (o, h) = (o.as_slice_mut().expect("unit column stride"), h.as_slice().expect("unit column stride"));
            for ((o, &h), &w) in o.iter_mut().zip(h).zip(w) {
                *o = if h > 0.0 { w } else { 0.0 };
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

/// Copies `src` into `dst` (same shape; any layout, a memcpy per row when contiguous).
pub(super) fn copy(mut dst: ArrayViewMut2<'_, f32>, src: ArrayView2<'_, f32>) {
    for (mut d, s) in dst.rows_mut().into_iter().zip(src.rows()) {
        match (d.as_slice_mut(), s.as_slice()) {
            (Some(d), Some(s)) => d.copy_from_slice(s),
            (_, _) => d.assign(&s),
        }
    }
}
