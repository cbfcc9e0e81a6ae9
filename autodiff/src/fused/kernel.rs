//! AVX-512 micro-kernels for the training step's two GEMM shapes, without packing A.
//!
//! The general kernel ([`crate::gemm::avx512`]) packs both operands on every call. With
//! K <= 155 and N = 128, packing A by scalar gathers costs about a third of the multiply, and
//! the weights (the B operand of 4 of the 7 passes) would be repacked for every chunk. Here:
//! - [`rows_packed`]: `C = epi(A B)` for a chunk of rows A (row-major) against weights packed
//!   once per step; the 12 x 32 register tile broadcasts A straight from its rows. The
//!   epilogue folds in accumulation, bias, ReLU or a ReLU *mask* read from the saved layer
//!   output (`[h > 0]`), so no pass re-reads the result.
//! - [`at_b`]: `C += P^T U` for the weight gradients: a row of P and a row of U at each depth
//!   are contiguous, so neither operand is packed.
//!
//! Each output element is summed over k in order, as the general kernel does.

use super::rows::Epilogue;
use ndarray::{ArrayView2, ArrayViewMut2};
use std::arch::x86_64::*;

/// Rows of the register tile.
const MR: usize = 12;
/// Columns of the register tile (two zmm).
pub(super) const NR: usize = 32;
/// Depth block of [`at_b`] (measured: 8% faster than unblocked 256-row chunks).
const GRAD_KC: usize = 64;

/// A `k x n` matrix packed into column panels of [`NR`]: `[panel][k][NR]`, zero padded.
pub(super) struct Packed {
    k: usize,
    n: usize,
    data: Vec<f32>,
}

impl Packed {
    /// Packs `b` (any layout).
    pub fn new(b: ArrayView2<'_, f32>) -> Packed {
        let (k, n) = b.dim();
        let mut data = vec![0.0; n.div_ceil(NR) * k * NR];
        for ((kk, j), &v) in b.indexed_iter() {
            data[((j / NR) * k + kk) * NR + j % NR] = v;
        }
        Packed { k, n, data }
    }
}

/// `C = epi(A B)`, A `m x k` and C `m x n` with unit column strides, on the calling thread.
///
/// # Panics
/// If the CPU lacks AVX-512F or shapes or strides disagree.
pub(super) fn rows_packed(a: ArrayView2<'_, f32>, b: &Packed, mut c: ArrayViewMut2<'_, f32>, epi: Epilogue<'_>) {
    assert!(std::arch::is_x86_feature_detected!("avx512f"), "AVX-512F not available");
    let (m, k) = a.dim();
    assert_eq!(k, b.k, "inner dimensions differ");
    assert_eq!(c.dim(), (m, b.n), "output shape");
    if m == 0 || b.n == 0 {
        return;
    }
    assert!(rows_ok(&a), "A needs unit column stride");
    assert!(rows_ok(&c.view()), "C needs unit column stride");
    if let Some(bias) = epi.bias {
        assert_eq!(bias.len(), b.n, "bias length");
    }
    if let Some(h) = &epi.mask {
        assert_eq!(h.dim(), (m, b.n), "mask shape");
        assert!(rows_ok(h), "mask needs unit column stride");
    }
    let (lda, ldc) = (ld(&a), ld(&c.view()));
    let mask = epi.mask.as_ref().map(|h| (h.as_ptr(), ld(h)));
    // SAFETY: the CPU has AVX-512F; pointers and strides describe the checked views.
    unsafe {
        rows_packed_impl(m, k, b, a.as_ptr(), lda, c.as_mut_ptr(), ldc, epi, mask);
    }
}

#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn rows_packed_impl(
    m: usize,
    k: usize,
    b: &Packed,
    a: *const f32,
    lda: usize,
    c: *mut f32,
    ldc: usize,
    epi: Epilogue<'_>,
    mask: Option<(*const f32, usize)>,
) {
    let panels = b.n.div_ceil(NR);
    // Panel-major: one packed panel of B (k x NR, 16 KiB at k = 128) stays in L1 while the
    // chunk's rows stream past it from L2.
    for p in 0..panels {
        for r0 in (0..m).step_by(MR) {
            let h = MR.min(m - r0);
            let c0 = p * NR;
            let (m0, m1) = col_masks(NR.min(b.n - c0));
            // SAFETY: row r0 + i < m and columns below n; the packed panel holds k x NR floats.
            unsafe {
                let t = Tile {
                    k,
                    a: a.add(r0 * lda),
                    lda,
                    b: b.data.as_ptr().add(p * k * NR),
                    c: c.add(r0 * ldc + c0),
                    ldc,
                    m0,
                    m1,
                    accumulate: epi.accumulate,
                    bias: epi.bias.map(|s| s.as_ptr().add(c0)),
                    relu: epi.relu,
                    mask: mask.map(|(ptr, ld)| (ptr.add(r0 * ld + c0), ld)),
                };
                match h {
                    12 => t.run::<12>(),
                    11 => t.run::<11>(),
                    10 => t.run::<10>(),
                    9 => t.run::<9>(),
                    8 => t.run::<8>(),
                    7 => t.run::<7>(),
                    6 => t.run::<6>(),
                    5 => t.run::<5>(),
                    4 => t.run::<4>(),
                    3 => t.run::<3>(),
                    2 => t.run::<2>(),
                    _ => t.run::<1>(),
                }
            }
        }
    }
}

/// Whether `x` is rows of contiguous floats at a nonnegative row stride (strides of axes of
/// length 1 do not matter; ndarray reports 0 for them).
fn rows_ok(x: &ArrayView2<'_, f32>) -> bool {
    (x.ncols() <= 1 || x.strides()[1] == 1) && (x.nrows() <= 1 || x.strides()[0] >= 0)
}

/// Row stride of a view [`rows_ok`] accepted (0 for a single row, where it is never used).
fn ld(x: &ArrayView2<'_, f32>) -> usize {
    if x.nrows() > 1 { x.strides()[0] as usize } else { 0 }
}

/// Lane masks for a panel `w` columns wide (`w <= NR`).
fn col_masks(w: usize) -> (__mmask16, __mmask16) {
    let m0 = if w >= 16 { 0xFFFF } else { ((1u32 << w) - 1) as u16 };
    let m1 = if w >= 32 {
        0xFFFF
    } else if w > 16 {
        ((1u32 << (w - 16)) - 1) as u16
    } else {
        0
    };
    (m0, m1)
}

/// One `H x NR` tile of [`rows_packed`].
struct Tile {
    k: usize,
    a: *const f32,
    lda: usize,
    b: *const f32,
    c: *mut f32,
    ldc: usize,
    m0: __mmask16,
    m1: __mmask16,
    accumulate: bool,
    bias: Option<*const f32>,
    relu: bool,
    mask: Option<(*const f32, usize)>,
}

impl Tile {
    /// # Safety
    /// AVX-512F; `H` rows of A (k floats each), of C and of the mask exist at the pointers.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn run<const H: usize>(&self) {
        let mut acc = [[_mm512_setzero_ps(); 2]; H];
        let mut b = self.b;
        // SAFETY (whole body): as the caller guarantees; masks keep C accesses inside n.
        unsafe {
            // Row pointers up front: the broadcasts then have independent addresses instead of
            // a chain of stride additions per depth step.
            let rows: [*const f32; H] = std::array::from_fn(|i| self.a.add(i * self.lda));
            for kk in 0..self.k {
                let b0 = _mm512_loadu_ps(b);
                let b1 = _mm512_loadu_ps(b.add(16));
                for (acc, row) in acc.iter_mut().zip(&rows) {
                    let x = _mm512_set1_ps(*row.add(kk));
                    acc[0] = _mm512_fmadd_ps(x, b0, acc[0]);
                    acc[1] = _mm512_fmadd_ps(x, b1, acc[1]);
                }
                b = b.add(NR);
            }
            let (m0, m1) = (self.m0, self.m1);
            let zero = _mm512_setzero_ps();
            let (bias0, bias1) = match self.bias {
                Some(p) => (_mm512_maskz_loadu_ps(m0, p), _mm512_maskz_loadu_ps(m1, p.add(16))),
                None => (zero, zero),
            };
            for (i, acc) in acc.iter().enumerate() {
                let p = self.c.add(i * self.ldc);
                let (mut r0, mut r1) = (acc[0], acc[1]);
                if self.accumulate {
                    r0 = _mm512_add_ps(r0, _mm512_maskz_loadu_ps(m0, p));
                    r1 = _mm512_add_ps(r1, _mm512_maskz_loadu_ps(m1, p.add(16)));
                }
                if self.bias.is_some() {
                    r0 = _mm512_add_ps(r0, bias0);
                    r1 = _mm512_add_ps(r1, bias1);
                }
                if self.relu {
                    r0 = _mm512_max_ps(r0, zero);
                    r1 = _mm512_max_ps(r1, zero);
                }
                if let Some((h, ldh)) = self.mask {
                    let h = h.add(i * ldh);
                    let k0 = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(m0, _mm512_maskz_loadu_ps(m0, h), zero);
                    let k1 = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(m1, _mm512_maskz_loadu_ps(m1, h.add(16)), zero);
                    r0 = _mm512_maskz_mov_ps(k0, r0);
                    r1 = _mm512_maskz_mov_ps(k1, r1);
                }
                _mm512_mask_storeu_ps(p, m0, r0);
                _mm512_mask_storeu_ps(p.add(16), m1, r1);
            }
        }
    }
}

/// `C += P^T U` (or `C = P^T U` unless `accumulate`) with P `k x m`, U `k x n`, C `m x n`,
/// all with unit column strides, on the calling thread.
///
/// # Panics
/// If the CPU lacks AVX-512F or shapes or strides disagree.
pub(super) fn at_b(p: ArrayView2<'_, f32>, u: ArrayView2<'_, f32>, mut c: ArrayViewMut2<'_, f32>, accumulate: bool) {
    assert!(std::arch::is_x86_feature_detected!("avx512f"), "AVX-512F not available");
    let (k, m) = p.dim();
    let n = u.ncols();
    assert_eq!(u.nrows(), k, "inner dimensions differ");
    assert_eq!(c.dim(), (m, n), "output shape");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c.fill(0.0);
        }
        return;
    }
    assert!(rows_ok(&p) && rows_ok(&u) && rows_ok(&c.view()), "operands need unit column strides");
    let (ldp, ldu, ldc) = (ld(&p), ld(&u), ld(&c.view()));
    // SAFETY: the CPU has AVX-512F; pointers and strides describe the checked views.
    unsafe { at_b_impl(k, m, n, p.as_ptr(), ldp, u.as_ptr(), ldu, c.as_mut_ptr(), ldc, accumulate) }
}

#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn at_b_impl(
    k: usize,
    m: usize,
    n: usize,
    p: *const f32,
    ldp: usize,
    u: *const f32,
    ldu: usize,
    c: *mut f32,
    ldc: usize,
    accumulate: bool,
) {
    // Depth blocks of GRAD_KC rows: one block's U panel (GRAD_KC x NR) and P columns stay in
    // L1 across the row tiles, where all 256 rows of a chunk would overflow it.
    for k0 in (0..k).step_by(GRAD_KC) {
        let kc = GRAD_KC.min(k - k0);
        for c0 in (0..n).step_by(NR) {
            let (m0, m1) = col_masks(NR.min(n - c0));
            for r0 in (0..m).step_by(MR) {
                // SAFETY: rows k0..k0+kc, columns r0 + i < m of P and c0 + j < n of U and C
                // (masked).
                unsafe {
                    let t = GradTile {
                        k: kc,
                        p: p.add(k0 * ldp + r0),
                        ldp,
                        u: u.add(k0 * ldu + c0),
                        ldu,
                        c: c.add(r0 * ldc + c0),
                        ldc,
                        m0,
                        m1,
                        accumulate: accumulate || k0 > 0,
                    };
                    match MR.min(m - r0) {
                        12 => t.run::<12>(),
                        11 => t.run::<11>(),
                        10 => t.run::<10>(),
                        9 => t.run::<9>(),
                        8 => t.run::<8>(),
                        7 => t.run::<7>(),
                        6 => t.run::<6>(),
                        5 => t.run::<5>(),
                        4 => t.run::<4>(),
                        3 => t.run::<3>(),
                        2 => t.run::<2>(),
                        _ => t.run::<1>(),
                    }
                }
            }
        }
    }
}

/// One `H x NR` tile of [`at_b`].
struct GradTile {
    k: usize,
    p: *const f32,
    ldp: usize,
    u: *const f32,
    ldu: usize,
    c: *mut f32,
    ldc: usize,
    m0: __mmask16,
    m1: __mmask16,
    /// Add to C (else overwrite it).
    accumulate: bool,
}

impl GradTile {
    /// # Safety
    /// AVX-512F; k rows of P (H floats from `p`) and of U (masked NR from `u`), H rows of C.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn run<const H: usize>(&self) {
        let mut acc = [[_mm512_setzero_ps(); 2]; H];
        let (m0, m1) = (self.m0, self.m1);
        // SAFETY (whole body): as the caller guarantees; masks keep U and C accesses inside n.
        unsafe {
            for kk in 0..self.k {
                let up = self.u.add(kk * self.ldu);
                let b0 = _mm512_maskz_loadu_ps(m0, up);
                let b1 = _mm512_maskz_loadu_ps(m1, up.add(16));
                let pp = self.p.add(kk * self.ldp);
                for (i, acc) in acc.iter_mut().enumerate() {
                    let x = _mm512_set1_ps(*pp.add(i));
                    acc[0] = _mm512_fmadd_ps(x, b0, acc[0]);
                    acc[1] = _mm512_fmadd_ps(x, b1, acc[1]);
                }
            }
            for (i, acc) in acc.iter().enumerate() {
                let cp = self.c.add(i * self.ldc);
                let (mut r0, mut r1) = (acc[0], acc[1]);
                if self.accumulate {
                    r0 = _mm512_add_ps(r0, _mm512_maskz_loadu_ps(m0, cp));
                    r1 = _mm512_add_ps(r1, _mm512_maskz_loadu_ps(m1, cp.add(16)));
                }
                _mm512_mask_storeu_ps(cp, m0, r0);
                _mm512_mask_storeu_ps(cp.add(16), m1, r1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, s};

    fn fill(shape: (usize, usize), seed: usize) -> Array2<f32> {
        Array2::from_shape_fn(shape, |(i, j)| (((i * 37 + j * 11 + seed * 7) % 23) as f32 - 11.0) / 8.0)
    }

    /// Entries are multiples of 1/8 below 2 in size and k <= 40, so every product and partial
    /// sum is exact in f32: the kernels must match the f64 loop exactly, whatever their order.
    #[test]
    fn kernels_match_naive_on_edges() {
        if !std::arch::is_x86_feature_detected!("avx512f") {
            eprintln!("no AVX-512 on this CPU; kernels not exercised");
            return;
        }
        for &(m, k, n) in &[(1, 1, 1), (11, 7, 33), (12, 27, 32), (25, 40, 65), (13, 3, 17)] {
            // A with a row stride wider than k (a view into a wider buffer), as the saved layers are.
            let wide = fill((m, k + 5), 1);
            let a = wide.slice(s![.., ..k]);
            let b = fill((k, n), 2);
            let bias = fill((1, n), 3);
            let h = fill((m, n), 4);
            let c0 = fill((m, n), 5);
            let exact = |i: usize, j: usize| (0..k).map(|q| f64::from(a[[i, q]]) * f64::from(b[[q, j]])).sum::<f64>();
            let packed = Packed::new(b.view());
            for (accumulate, bias_on, relu, mask_on) in
                [(false, true, true, false), (true, false, false, false), (false, false, false, true)]
            {
                let mut c = c0.clone();
                let epi = Epilogue {
                    accumulate,
                    bias: bias_on.then(|| bias.as_slice().unwrap()),
                    relu,
                    mask: mask_on.then(|| h.view()),
                };
                rows_packed(a, &packed, c.view_mut(), epi);
                for ((i, j), &got) in c.indexed_iter() {
                    let mut want = exact(i, j);
                    if accumulate {
                        want += f64::from(c0[[i, j]]);
                    }
                    if bias_on {
                        want += f64::from(bias[[0, j]]);
                    }
                    if relu {
                        want = want.max(0.0);
                    }
                    if mask_on && h[[i, j]] <= 0.0 {
                        want = 0.0;
                    }
                    assert_eq!(
                        f64::from(got),
                        want,
                        "rows_packed {m}x{k}x{n} {accumulate} {bias_on} {mask_on} at {i},{j}"
                    );
                }
            }
            // at_b: C += P^T U with P = a^T's source layout (k x m) and U = b-shaped (k x n).
            let p = fill((k, m), 6);
            for accumulate in [true, false] {
                let mut c = c0.clone();
                at_b(p.view(), b.view(), c.view_mut(), accumulate);
                for ((i, j), &got) in c.indexed_iter() {
                    let mut want = (0..k).map(|q| f64::from(p[[q, i]]) * f64::from(b[[q, j]])).sum::<f64>();
                    if accumulate {
                        want += f64::from(c0[[i, j]]);
                    }
                    assert_eq!(f64::from(got), want, "at_b {m}x{k}x{n} {accumulate} at {i},{j}");
                }
            }
        }
    }
}
