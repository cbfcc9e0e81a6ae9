//! AVX-512 micro-kernels for the training step's two GEMM shapes, without packing A.
//!
//! The general kernel ([`crate::gemm::avx512`]) packs both operands on every call. With
//! K <= 155 and N = 128, packing A by scalar gathers costs about a third of the multiply, and
//! the weights (the B operand of 4 of the 7 passes) would be repacked for every chunk. Here:
//! - [`rows_packed`]: `C = epi(A B)` for a chunk of rows A (row-major) against weights packed
//!   once per step; the 6 x 64 register tile broadcasts A straight from its rows. The
//!   epilogue folds in accumulation, bias, ReLU or a ReLU *mask* read from the saved layer
//!   output (`[h > 0]`), so no pass re-reads the result.
//! - [`at_b`]: `C += P^T U` for the weight gradients: a row of P and a row of U at each depth
//!   are contiguous, so neither operand is packed.
//!
//! Each output element is summed over k in order, as the general kernel does.

use super::rows::Epilogue;
use ndarray::{ArrayView2, ArrayViewMut2};
use std::arch::x86_64::*;

/// Rows of [`rows_packed`]'s register tile.
const ROWS_MR: usize = 6;
/// Columns of [`rows_packed`]'s register tile and packed panels (four zmm): 6 x 64 loads 10
/// vectors per 24 FMAs where 12 x 32 loads 14, needs 6 row pointers of A where 12 spill into
/// a chain of address additions, and reads each row of A twice per 128 columns, not 4 times
/// (measured alone, one thread, in L2: 160-168 GFLOP/s against 144-153).
const PANEL: usize = 64;
/// Rows of [`at_b`]'s register tile (its P operand is broadcast from one contiguous row, so
/// 12 need one pointer).
const GRAD_MR: usize = 12;
/// Columns of [`at_b`]'s register tile (two zmm; 6 x 64 measured 4% slower here).
const GRAD_PANEL: usize = 32;
/// Floats per zmm.
const LANES: usize = 16;
/// Depth block of [`at_b`] (measured on 256-row chunks: 8% faster than unblocked).
const GRAD_KC: usize = 64;

/// Runs `$run!(H)` for the tile height `$h`, one of the listed literals (a const generic
/// needs a literal, so each height a kernel can meet is its own arm).
macro_rules! by_height {
    ($h:expr, $run:ident, [$($n:literal)*]) => {
        match $h {
            $($n => $run!($n),)*
            h => unreachable!("tile height {h}"),
        }
    };
}

/// A `k x n` matrix packed into column panels of [`PANEL`]: `[panel][k][PANEL]`, zero padded.
pub(super) struct Packed {
    k: usize,
    n: usize,
    data: Vec<f32>,
}

impl Packed {
    /// Packs `b` (any layout).
    pub fn new(b: ArrayView2<'_, f32>) -> Packed {
        let (k, n) = b.dim();
        let mut data = vec![0.0; n.div_ceil(PANEL) * k * PANEL];
        // Row by row into each panel (an element-wise indexed scatter cost ~1% of a step).
        for (kk, row) in b.rows().into_iter().enumerate() {
            for (p, panel) in data.chunks_exact_mut(k * PANEL).enumerate() {
                let cols = p * PANEL..(p * PANEL + PANEL).min(n);
                let dst = &mut panel[kk * PANEL..kk * PANEL + cols.len()];
                dst.iter_mut().zip(row.slice(ndarray::s![cols])).for_each(|(d, &v)| *d = v);
            }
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
    let panels = b.n.div_ceil(PANEL);
    // Panel-major: one packed panel of B (k x PANEL, 32 KiB at k = 128) stays in L1 while the
    // chunk's rows stream past it from L2.
    for p in 0..panels {
        let c0 = p * PANEL;
        let w = PANEL.min(b.n - c0);
        let masks = lane_masks(w);
        for r0 in (0..m).step_by(ROWS_MR) {
            // SAFETY: row r0 + i < m and columns below n; the packed panel holds k x PANEL floats.
            unsafe {
                let t = Tile {
                    k,
                    a: a.add(r0 * lda),
                    lda,
                    b: b.data.as_ptr().add(p * k * PANEL),
                    c: c.add(r0 * ldc + c0),
                    ldc,
                    masks,
                    accumulate: epi.accumulate,
                    bias: epi.bias.map(|s| s.as_ptr().add(c0)),
                    relu: epi.relu,
                    mask: mask.map(|(ptr, ld)| (ptr.add(r0 * ld + c0), ld)),
                };
                macro_rules! by_vectors {
                    ($h:literal) => {
                        match w.div_ceil(LANES) {
                            4 => t.run::<$h, 4>(),
                            3 => t.run::<$h, 3>(),
                            2 => t.run::<$h, 2>(),
                            _ => t.run::<$h, 1>(),
                        }
                    };
                }
                by_height!(ROWS_MR.min(m - r0), by_vectors, [6 5 4 3 2 1]);
            }
        }
    }
}

/// Lane masks of the four zmm of a panel `w` columns wide (`w <= PANEL`).
fn lane_masks(w: usize) -> [__mmask16; 4] {
    std::array::from_fn(|v| {
        let live = w.saturating_sub(v * LANES).min(LANES);
        ((1u32 << live) - 1) as u16
    })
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

/// The depth loop of a [`rows_packed`] tile: `H` rows of A (at `a`, row stride `lda`) times
/// `V` zmm of a packed panel. Not inlined, so that the accumulators live in registers whatever
/// the epilogue does with them (inlined, LLVM kept a memory copy of the array when it did not
/// unroll the epilogue, and stored all 24 zmm on every depth step: 2.5x slower).
///
/// # Safety
/// AVX-512F; `H` rows of `k` floats at `a`, and `k` rows of `PANEL` floats at `b`.
#[target_feature(enable = "avx512f")]
#[inline(never)]
unsafe fn products<const H: usize, const V: usize>(
    k: usize,
    a: *const f32,
    lda: usize,
    mut b: *const f32,
) -> [[__m512; V]; H] {
    let mut acc = [[_mm512_setzero_ps(); V]; H];
    // SAFETY (whole body): as the caller guarantees.
    unsafe {
        let rows: [*const f32; H] = std::array::from_fn(|i| a.add(i * lda));
        for kk in 0..k {
            let bv: [__m512; V] = std::array::from_fn(|v| _mm512_loadu_ps(b.add(v * LANES)));
            for (acc, row) in acc.iter_mut().zip(&rows) {
                let x = _mm512_set1_ps(*row.add(kk));
                for (acc, &bv) in acc.iter_mut().zip(&bv) {
                    *acc = _mm512_fmadd_ps(x, bv, *acc);
                }
            }
            b = b.add(PANEL);
        }
    }
    acc
}

/// One `H x PANEL` tile of [`rows_packed`].
struct Tile {
    k: usize,
    a: *const f32,
    lda: usize,
    b: *const f32,
    c: *mut f32,
    ldc: usize,
    masks: [__mmask16; 4],
    accumulate: bool,
    bias: Option<*const f32>,
    relu: bool,
    mask: Option<(*const f32, usize)>,
}

impl Tile {
    /// The tile's first `V` zmm of columns (the rest are past n).
    ///
    /// # Safety
    /// AVX-512F; `H` rows of A (k floats each), of C and of the mask exist at the pointers.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn run<const H: usize, const V: usize>(&self) {
        // SAFETY (whole body): as the caller guarantees; the packed panel is zero padded to
        // PANEL columns, and masks keep C, bias and mask accesses inside n.
        unsafe {
            let acc = products::<H, V>(self.k, self.a, self.lda, self.b);
            let zero = _mm512_setzero_ps();
            let bias: [__m512; V] = std::array::from_fn(|v| match self.bias {
                Some(p) => _mm512_maskz_loadu_ps(self.masks[v], p.add(v * LANES)),
                None => zero,
            });
            for (i, acc) in acc.iter().enumerate() {
                let p = self.c.add(i * self.ldc);
                for v in 0..V {
                    let (m, at) = (self.masks[v], v * LANES);
                    let mut r = acc[v];
                    if self.accumulate {
                        r = _mm512_add_ps(r, _mm512_maskz_loadu_ps(m, p.add(at)));
                    }
                    if self.bias.is_some() {
                        r = _mm512_add_ps(r, bias[v]);
                    }
                    if self.relu {
                        r = _mm512_max_ps(r, zero);
                    }
                    if let Some((h, ldh)) = self.mask {
                        let hv = _mm512_maskz_loadu_ps(m, h.add(i * ldh + at));
                        r = _mm512_maskz_mov_ps(_mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(m, hv, zero), r);
                    }
                    _mm512_mask_storeu_ps(p.add(at), m, r);
                }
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
    // Depth blocks of GRAD_KC rows: one block's U panel (GRAD_KC x GRAD_PANEL) and P columns
    // stay in L1 across the row tiles, where a whole chunk's rows would overflow it.
    for k0 in (0..k).step_by(GRAD_KC) {
        let kc = GRAD_KC.min(k - k0);
        for c0 in (0..n).step_by(GRAD_PANEL) {
            let w = GRAD_PANEL.min(n - c0);
            let masks = lane_masks(w);
            for r0 in (0..m).step_by(GRAD_MR) {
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
                        masks,
                        accumulate: accumulate || k0 > 0,
                    };
                    macro_rules! by_vectors {
                        ($h:literal) => {
                            if w > LANES { t.run::<$h, 2>() } else { t.run::<$h, 1>() }
                        };
                    }
                    by_height!(GRAD_MR.min(m - r0), by_vectors, [12 11 10 9 8 7 6 5 4 3 2 1]);
                }
            }
        }
    }
}

/// The depth loop of an [`at_b`] tile: `sum_k P[k, i] U[k, ..]` for `H` columns of P and `V`
/// zmm of U. Not inlined, for the reason [`products`] is not.
///
/// # Safety
/// AVX-512F; `k` rows of P (`H` floats from `p`, stride `ldp`) and of U (masked, stride `ldu`).
#[target_feature(enable = "avx512f")]
#[inline(never)]
unsafe fn grad_products<const H: usize, const V: usize>(
    k: usize,
    p: *const f32,
    ldp: usize,
    u: *const f32,
    ldu: usize,
    masks: [__mmask16; 4],
) -> [[__m512; V]; H] {
    let mut acc = [[_mm512_setzero_ps(); V]; H];
    // SAFETY (whole body): as the caller guarantees.
    unsafe {
        for kk in 0..k {
            let up = u.add(kk * ldu);
            let bv: [__m512; V] = std::array::from_fn(|v| _mm512_maskz_loadu_ps(masks[v], up.add(v * LANES)));
            let pp = p.add(kk * ldp);
            for (i, acc) in acc.iter_mut().enumerate() {
                let x = _mm512_set1_ps(*pp.add(i));
                for (acc, &bv) in acc.iter_mut().zip(&bv) {
                    *acc = _mm512_fmadd_ps(x, bv, *acc);
                }
            }
        }
    }
    acc
}

/// One `H x GRAD_PANEL` tile of [`at_b`].
struct GradTile {
    k: usize,
    p: *const f32,
    ldp: usize,
    u: *const f32,
    ldu: usize,
    c: *mut f32,
    ldc: usize,
    masks: [__mmask16; 4],
    /// Add to C (else overwrite it).
    accumulate: bool,
}

impl GradTile {
    /// The tile's first `V` zmm of columns (the rest are past n).
    ///
    /// # Safety
    /// AVX-512F; k rows of P (H floats from `p`) and of U (masked, from `u`), H rows of C.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn run<const H: usize, const V: usize>(&self) {
        // SAFETY (whole body): as the caller guarantees; masks keep U and C accesses inside n.
        unsafe {
            let acc = grad_products::<H, V>(self.k, self.p, self.ldp, self.u, self.ldu, self.masks);
            for (i, acc) in acc.iter().enumerate() {
                let cp = self.c.add(i * self.ldc);
                for (v, &r) in acc.iter().enumerate() {
                    let (m, at) = (self.masks[v], v * LANES);
                    let r = if self.accumulate { _mm512_add_ps(r, _mm512_maskz_loadu_ps(m, cp.add(at))) } else { r };
                    _mm512_mask_storeu_ps(cp.add(at), m, r);
                }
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
        for &(m, k, n) in &[(1, 1, 1), (11, 7, 33), (12, 27, 32), (25, 40, 65), (13, 3, 17), (7, 5, 100), (6, 9, 64)] {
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
