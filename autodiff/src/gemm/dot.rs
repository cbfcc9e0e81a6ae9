//! The dot-product kernel: `C = epi(A B)` with each element one dot product of a row of A and
//! a column of B, for outputs too narrow for a panel (a network's last layer of 1 or 3 outputs).
//!
//! The row tile ([`super::driver::rows_packed`]) spreads C's columns over the lanes, so n = 3
//! outputs leave 13 of 16 lanes idle and every multiply-add costs a broadcast of A. Here the
//! lanes run along k instead: a row of A and a row of `B^T` (`o x k`, contiguous) are multiplied
//! [`DOT_LANES`] at a time into partial sums that are added up once per element: the faster
//! kernel up to [`super::NARROW`] outputs (measured there).
//!
//! Every SIMD kernel splits each dot product into the same [`DOT_LANES`] partial sums (one zmm,
//! or two ymm), runs k in the same order (the last block masked) and adds the partial sums in the
//! same tree, so AVX2 and AVX-512 give the same bits here too.

use super::Epilogue;
use super::simd::{Out, RowMajor, Simd};
use ndarray::{ArrayView2, ArrayViewMut2};

/// Floats of k one step of the dot-product tile covers: one AVX-512 vector, two AVX2 ones.
pub(super) const DOT_LANES: usize = 16;

/// One dot-product tile's work: `C[i, j] = epi(sum_kk A[i, kk] Bt[j, kk])` for `H` rows of A
/// and `O` rows of `Bt`.
///
/// Valid when: `H` rows of A (as rows) and `O` rows of `Bt` at `bt` (row stride `ldb`) hold `k`
/// readable floats each; `H` rows of C at `out.c` (row stride `out.ldc`) hold `O` floats, as do
/// the bias and mask rows when given.
pub(super) struct DotTile {
    pub k: usize,
    pub a: RowMajor,
    pub bt: *const f32,
    pub ldb: usize,
    pub out: Out,
}

/// The tile's depth loop and store, `P` vectors per [`DOT_LANES`] floats. Each ISA wraps it in
/// a function of its own compiled with its features (as [`super::simd::products`]).
///
/// # Safety
/// As [`DotTile`] describes; the CPU has `S`; `P * S::LANES == DOT_LANES`.
#[inline(always)]
pub(super) unsafe fn dots<S: Simd, const H: usize, const O: usize, const P: usize>(t: &DotTile) {
    debug_assert_eq!(P * S::LANES, DOT_LANES);
    // SAFETY (whole body): as the caller guarantees; the last block's loads are masked to k.
    unsafe {
        let mut acc = [[[S::zero(); P]; O]; H];
        let full = t.k / DOT_LANES * DOT_LANES;
        for kk in (0..full).step_by(DOT_LANES) {
            block::<S, H, O, P>(t, &mut acc, kk, |ptr, _| S::load(ptr));
        }
        let rest = t.k - full;
        if rest > 0 {
            let masks: [S::Mask; P] = std::array::from_fn(|p| S::mask(rest.saturating_sub(p * S::LANES).min(S::LANES)));
            block::<S, H, O, P>(t, &mut acc, full, |ptr, p| S::load_masked(ptr, masks[p]));
        }
        for (i, acc) in acc.iter().enumerate() {
            for (j, parts) in acc.iter().enumerate() {
                // Two ymm halves first: lane i plus lane i + 8, as the zmm's first halving.
                let v = parts[1..].iter().fold(parts[0], |s, &p| S::add(s, p));
                t.out.store_one(i, j, S::sum_halves(v));
            }
        }
    }
}

/// One step of [`dots`]: depths `kk..kk + DOT_LANES` of every row and output, loaded by `load`
/// (given a pointer and which of the `P` vectors it is).
///
/// # Safety
/// As [`dots`]; `load` reads only what the tile may.
#[inline(always)]
unsafe fn block<S: Simd, const H: usize, const O: usize, const P: usize>(
    t: &DotTile,
    acc: &mut [[[S::V; P]; O]; H],
    kk: usize,
    load: impl Fn(*const f32, usize) -> S::V,
) {
    // SAFETY (whole body): as the caller guarantees.
    unsafe {
        let w: [[S::V; P]; O] =
            std::array::from_fn(|j| std::array::from_fn(|p| load(t.bt.add(j * t.ldb + kk + p * S::LANES), p)));
        for (i, acc) in acc.iter_mut().enumerate() {
            let row = t.a.ptr.add(i * t.a.ld + kk);
            let x: [S::V; P] = std::array::from_fn(|p| load(row.add(p * S::LANES), p));
            for (acc, w) in acc.iter_mut().zip(&w) {
                for p in 0..P {
                    acc[p] = S::fmadd(x[p], w[p], acc[p]);
                }
            }
        }
    }
}

impl Out {
    /// Stores element `(i, j)` of the tile through the epilogue, in the order of the vector
    /// store ([`super::simd::store`]): `alpha`, `+ C`, `+ bias`, ReLU (NaN to 0), mask.
    ///
    /// # Safety
    /// `(i, j)` lies in C (and the bias and mask).
    #[inline(always)]
    unsafe fn store_one(&self, i: usize, j: usize, x: f32) {
        // SAFETY: as the caller guarantees.
        unsafe {
            let p = self.c.add(i * self.ldc + j);
            let mut r = if self.alpha == 1.0 { x } else { x * self.alpha };
            if self.accumulate {
                r += *p;
            }
            if let Some(b) = self.bias {
                r += *b.add(j);
            }
            // NaN fails both comparisons: 0, as maxps and the mask's compare give.
            let live = |v: f32| v > 0.0;
            if self.relu && !live(r) {
                r = 0.0;
            }
            if let Some((h, ld)) = self.mask
                && !live(*h.add(i * ld + j))
            {
                r = 0.0;
            }
            *p = r;
        }
    }
}

/// `C = epi(A Bt^T)` with `Bt` B's transpose (`n x k`), on the calling thread. A and `Bt` may
/// have any layout (copied when their rows are not contiguous); C and the mask need contiguous
/// rows.
///
/// # Panics
/// If the CPU lacks `S`, shapes disagree, or C or the mask do not have unit column strides.
pub(super) fn rows_dot<S: Simd>(
    a: ArrayView2<'_, f32>,
    bt: ArrayView2<'_, f32>,
    mut c: ArrayViewMut2<'_, f32>,
    epi: Epilogue<'_>,
) {
    use super::driver::{as_rows, contiguous_out, ld};
    assert!(S::available(), "the CPU lacks this kernel's instruction set");
    let ((m, k), (n, k2)) = (a.dim(), bt.dim());
    let Some(base) = contiguous_out(m, k, k2, n, &mut c, &epi) else {
        return;
    };
    let (a, bt) = (as_rows(a), as_rows(bt));
    let (ap, lda, bp, ldb) = (a.as_ptr(), ld(&a.view()), bt.as_ptr(), ld(&bt.view()));
    for j0 in (0..n).step_by(S::DOT_O) {
        let o = S::DOT_O.min(n - j0);
        for r0 in (0..m).step_by(S::DOT_H) {
            // SAFETY: the CPU has S; rows r0.. of A, j0..j0+o of Bt hold k floats each, and C's
            // (and the epilogue's) rows r0.. hold columns j0..j0+o.
            unsafe {
                let t = DotTile {
                    k,
                    a: RowMajor { ptr: ap.add(r0 * lda), ld: lda },
                    bt: bp.add(j0 * ldb),
                    ldb,
                    out: base.at(r0, j0, o),
                };
                S::dot_tile(&t, S::DOT_H.min(m - r0), o);
            }
        }
    }
}
