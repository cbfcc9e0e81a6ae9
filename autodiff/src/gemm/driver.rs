//! The loops around the register tile ([`super::simd`]), written once for every instruction
//! set: which tile covers which part of C, what is packed, and which threads run what.
//!
//! - [`gemm`]: `C = epi(alpha A B)` for any shapes and layouts, BLIS-like: B packed once into
//!   `KC x width` panels (in L1 while an `MC x KC` block of A sits in L2), row blocks of C split
//!   over the cores. An A with contiguous rows (the tape's forward products) is broadcast from
//!   them by the row tile, as in `rows_packed`; any other A (a transposed one: the weight
//!   gradients `X^T G`) is packed into micro-panels for the general tile. Skipping the packing
//!   measured, one thread, best of many: 4096 x 128 x 128 AVX-512 118 -> 165 GFLOP/s, AVX2
//!   87 -> 96; 4096 x 27 x 128 AVX-512 110 -> 138, AVX2 75 -> 83.
//! - [`rows_packed`]: `C = epi(A B)` for a chunk of rows against a [`Packed`] weight, on the
//!   calling thread. With K <= 155 and N = 128, packing A by scalar gathers costs about a
//!   third of the multiply, and the weights would be repacked for every chunk; here the tile
//!   broadcasts A straight from its rows, and one panel of B stays in L1 while the chunk's rows
//!   stream past it from L2 (panel-major order).
//! - [`at_b`]: `C = epi(P^T U)` for weight gradients, on the calling thread: a row of P and a
//!   row of U at each depth are contiguous, so neither is packed.
//!
//! The depth blocks ([`KC`], [`GRAD_KC`]) are the same for every instruction set, so every
//! SIMD kernel rounds the same way.

use super::Epilogue;
use super::packed::{Aligned, Packed, pack_panels};
use super::simd::{KMajor, Out, RowMajor, Simd, Tile};
use crate::par::for_ranges;
use ndarray::{Array2, ArrayView2, ArrayViewMut2, CowArray, Ix2};
use std::cell::Cell;
use std::ops::Range;

/// Depth of one block of the general kernel: 256 x 32 floats of B (32 KiB, AVX-512) fit a
/// 48 KiB L1, 256 x 16 (16 KiB, AVX2) a 32 KiB one.
pub(super) const KC: usize = 256;
/// Most rows of A packed at once (120 x 256 floats = 120 KiB, inside a 512 KiB L2); a
/// multiple of every tile height.
const MC_MAX: usize = 120;
/// Below this many multiply-adds the general kernel runs on one thread (a fork costs ~5-10 us).
const PAR_MIN_FLOPS: usize = 1 << 19;
/// Depth block of [`at_b`] (measured with AVX-512 on 256-row chunks: 8% faster than
/// unblocked): one block's U panel and P columns stay in L1 across the row tiles.
const GRAD_KC: usize = 64;

thread_local! {
    static PACK_A: Cell<Vec<f32>> = const { Cell::new(Vec::new()) };
    static PACK_B: Cell<Aligned> = Cell::new(Aligned::default());
}

/// Whether `x` is rows of contiguous floats at a nonnegative row stride (strides of axes of
/// length 1 do not matter; ndarray reports 0 for some of them).
pub(super) fn rows_ok(x: &ArrayView2<'_, f32>) -> bool {
    (x.ncols() <= 1 || x.strides()[1] == 1) && (x.nrows() <= 1 || x.strides()[0] >= 0)
}

/// Row stride of a view [`rows_ok`] accepted (0 for a single row, where it is never used).
pub(super) fn ld(x: &ArrayView2<'_, f32>) -> usize {
    if x.nrows() > 1 { x.strides()[0] as usize } else { 0 }
}

/// `x` itself when [`rows_ok`], else a row-major copy.
pub(super) fn as_rows<'a>(x: ArrayView2<'a, f32>) -> CowArray<'a, f32, Ix2> {
    if rows_ok(&x) { CowArray::from(x) } else { CowArray::from(x.as_standard_layout().into_owned()) }
}

/// The epilogue's pointers at C's origin (for the last depth block; see [`Out::block`]).
pub(super) fn out(c: &mut ArrayViewMut2<'_, f32>, alpha: f32, epi: &Epilogue<'_>) -> Out {
    let c = c.view_mut();
    Out {
        c: c.as_ptr() as *mut f32,
        ldc: ld(&c.view()),
        w: 0,
        alpha,
        accumulate: epi.accumulate,
        bias: epi.bias.map(<[f32]>::as_ptr),
        relu: epi.relu,
        mask: epi.mask.as_ref().map(|h| (h.as_ptr(), ld(h))),
    }
}

impl Out {
    /// The store of one depth block: blocks after the first add to C, and only the last
    /// applies the bias, ReLU and mask.
    fn block(self, first: bool, last: bool) -> Out {
        let accumulate = self.accumulate || !first;
        if last { Out { accumulate, ..self } } else { Out { accumulate, bias: None, relu: false, mask: None, ..self } }
    }
}

/// Checks shapes and the epilogue; false when there is nothing to compute.
pub(super) fn check(m: usize, k: usize, k2: usize, n: usize, c: (usize, usize), epi: &Epilogue<'_>) -> bool {
    assert_eq!(k, k2, "inner dimensions differ");
    assert_eq!(c, (m, n), "output shape");
    epi.check(m, n);
    m > 0 && n > 0
}

/// [`check`] for the single-thread entry points, whose C and mask must have contiguous rows: the epilogue's
/// pointers at C's origin ([`out`]), or `None` when there is nothing to compute.
pub(super) fn contiguous_out(
    m: usize,
    k: usize,
    k2: usize,
    n: usize,
    c: &mut ArrayViewMut2<'_, f32>,
    epi: &Epilogue<'_>,
) -> Option<Out> {
    if !check(m, k, k2, n, c.dim(), epi) {
        return None;
    }
    assert!(rows_ok(&c.view()), "C needs unit column stride");
    assert!(epi.mask.is_none_or(|h| rows_ok(&h)), "mask needs unit column stride");
    Some(out(c, 1.0, epi))
}

/// `C = epi(alpha A B)`, any layouts, over the cores unless `parallel` is false (for callers
/// that already split work).
///
/// # Panics
/// If the CPU lacks `S`, the shapes disagree, or the epilogue does not fit C.
pub(super) fn gemm<S: Simd>(
    alpha: f32,
    a: ArrayView2<'_, f32>,
    b: ArrayView2<'_, f32>,
    mut c: ArrayViewMut2<'_, f32>,
    epi: Epilogue<'_>,
    parallel: bool,
) {
    assert!(S::available(), "the CPU lacks this kernel's instruction set");
    let ((m, k), (k2, n)) = (a.dim(), b.dim());
    if !check(m, k, k2, n, c.dim(), &epi) {
        return;
    }
    if k == 0 || alpha == 0.0 || !rows_ok(&c.view()) || epi.mask.is_some_and(|h| !rows_ok(&h)) {
        // Degenerate or rare layouts: compute into a row-major temporary and fold it in.
        let mut tmp = Array2::<f32>::zeros((m, n));
        if k > 0 && alpha != 0.0 {
            gemm::<S>(alpha, a, b, tmp.view_mut(), Epilogue::default(), parallel);
        }
        epi.fold(c, tmp.view());
        return;
    }
    // A with contiguous rows is broadcast from them by the row tile, as in rows_packed: packing
    // it would cost a scalar gather per element, a large part of the work at small k.
    let direct = rows_ok(&a);
    let (mr, width) = if direct { (S::ROWS_H, S::ROWS_V * S::LANES) } else { (S::GEMM_H, S::GEMM_V * S::LANES) };
    let mut bp = PACK_B.take();
    pack_panels(&b, width, KC, &mut bp);
    let base = out(&mut c, alpha, &epi);
    let serial = !parallel || m * n * k < PAR_MIN_FLOPS;
    let threads = if serial { 1 } else { rayon::current_num_threads().max(1) };
    let mc = MC_MAX.min(m.div_ceil(threads).div_ceil(mr) * mr);
    let blocks = m.div_ceil(mc);
    let run = |range: std::ops::Range<usize>| {
        let mut pa = PACK_A.take();
        if !direct {
            pa.resize(mc * KC.min(k), 0.0);
        }
        for blk in range {
            let (r0, rows) = (blk * mc, mc.min(m - blk * mc));
            // SAFETY: each block writes only rows r0..r0+rows of C, disjoint across tasks.
            unsafe {
                if direct {
                    row_block::<S>(&a, r0..r0 + rows, n, bp.get(), KC, base)
                } else {
                    block::<S>(&a, r0, rows, n, &bp, &mut pa, base)
                }
            }
        }
        PACK_A.set(pa);
    };
    if serial {
        let _g = crate::ftz::FtzGuard::new();
        run(0..blocks);
    } else {
        for_ranges(blocks, 1, run);
    }
    PACK_B.set(bp);
}

/// Packs rows `r0..r0+rows`, depths `k0..k0+kc` of A into `[micro-panel][kk][mr]`, zero
/// padded to whole micro-panels. Reads along A's unit-stride axis: a transposed A (the tape's
/// weight gradients, `X^T G`) gathers a row of the micro-panel from one contiguous run.
fn pack_a(a: &ArrayView2<'_, f32>, r0: usize, rows: usize, k0: usize, kc: usize, mr: usize, out: &mut [f32]) {
    let (rs, cs) = (a.strides()[0], a.strides()[1]);
    let base = a.as_ptr();
    // SAFETY (both loops): (r, kk) with r < r0 + rows <= m and kk < k0 + kc <= k is inside A.
    let at = |r: usize, kk: usize| unsafe { *base.offset(r as isize * rs + kk as isize * cs) };
    for (mp, dst) in out[..rows.div_ceil(mr) * kc * mr].chunks_exact_mut(kc * mr).enumerate() {
        let (top, h) = (r0 + mp * mr, mr.min(rows - mp * mr));
        if rs == 1 && cs != 1 {
            for (kk, d) in dst.chunks_exact_mut(mr).enumerate() {
                d[..h].iter_mut().enumerate().for_each(|(i, d)| *d = at(top + i, k0 + kk));
                d[h..].fill(0.0);
            }
        } else {
            for i in 0..mr {
                if i < h {
                    (0..kc).for_each(|kk| dst[kk * mr + i] = at(top + i, k0 + kk));
                } else {
                    (0..kc).for_each(|kk| dst[kk * mr + i] = 0.0);
                }
            }
        }
    }
}

/// Rows `r0..r0+rows` of C against all of B (packed by [`pack_panels`]), depth block by
/// depth block.
///
/// # Safety
/// `base` describes a row-major C (and epilogue) holding those rows; the CPU has `S`.
unsafe fn block<S: Simd>(
    a: &ArrayView2<'_, f32>,
    r0: usize,
    rows: usize,
    n: usize,
    bp: &Aligned,
    pa: &mut [f32],
    base: Out,
) {
    let (k, mr, width) = (a.ncols(), S::GEMM_H, S::GEMM_V * S::LANES);
    let panels = n.div_ceil(width);
    for kb in (0..k).step_by(KC) {
        let kc = KC.min(k - kb);
        pack_a(a, r0, rows, kb, kc, mr, pa);
        let out = base.block(kb == 0, kb + kc == k);
        for p in 0..panels {
            let c0 = p * width;
            let w = width.min(n - c0);
            let b = bp.get()[kb * panels * width + p * kc * width..].as_ptr();
            for mp in 0..rows.div_ceil(mr) {
                // SAFETY: the caller guarantees C's rows; the packed panels are zero padded and
                // the store is masked to the w live columns.
                unsafe {
                    let t = Tile {
                        k: kc,
                        a: KMajor { ptr: pa[mp * kc * mr..].as_ptr(), ld: mr },
                        b,
                        ldb: width,
                        out: out.at(r0 + mp * mr, c0, w),
                    };
                    S::deep_tile::<false>(&t, mr.min(rows - mp * mr), w.div_ceil(S::LANES));
                }
            }
        }
    }
}

/// `C = epi(A B)` with B packed for `S` ([`Packed`]), on the calling thread. A may have any
/// layout (copied when its rows are not contiguous); C and the mask need contiguous rows.
///
/// # Panics
/// If the CPU lacks `S`, `b` was packed for another tile width, shapes disagree, or C or the
/// mask do not have unit column strides.
pub(super) fn rows_packed<S: Simd>(
    a: ArrayView2<'_, f32>,
    b: &Packed,
    mut c: ArrayViewMut2<'_, f32>,
    epi: Epilogue<'_>,
) {
    assert!(S::available(), "the CPU lacks this kernel's instruction set");
    let (m, k) = a.dim();
    let (k2, n) = b.dim();
    assert_eq!(b.width, S::ROWS_V * S::LANES, "packed for another kernel");
    let Some(base) = contiguous_out(m, k, k2, n, &mut c, &epi) else {
        return;
    };
    let a = as_rows(a);
    // SAFETY: the CPU has S; A's rows are contiguous, C and the mask hold m rows, and the
    // packing is one depth block of k rows.
    unsafe { row_block::<S>(&a.view(), 0..m, n, b.data(), k.max(1), base) }
}

/// Rows `rows` of C against B packed by [`pack_panels`] at the row tile's width in depth blocks
/// of `kc`, A broadcast straight from its (contiguous) rows: panel by panel, so one panel of B
/// stays in L1 while the rows stream past it from L2.
///
/// # Safety
/// The CPU has `S`; A's rows are contiguous; `base` describes a C (and epilogue) with unit
/// column stride holding those rows.
unsafe fn row_block<S: Simd>(a: &ArrayView2<'_, f32>, rows: Range<usize>, n: usize, bp: &[f32], kc: usize, base: Out) {
    let (k, width) = (a.ncols(), S::ROWS_V * S::LANES);
    let (ap, lda) = (a.as_ptr(), ld(a));
    let panels = n.div_ceil(width);
    // At least one depth block, so that k = 0 still writes C = epi(0).
    for kb in (0..k.max(1)).step_by(kc) {
        let depth = kc.min(k - kb);
        let out = base.block(kb == 0, kb + depth >= k);
        for p in 0..panels {
            let c0 = p * width;
            let w = width.min(n - c0);
            let panel = bp[(kb * panels + p * depth) * width..].as_ptr();
            for r0 in rows.clone().step_by(S::ROWS_H) {
                // SAFETY: as the caller guarantees; the panel holds depth x width floats and the
                // store is masked to the w live columns.
                unsafe {
                    let a = RowMajor { ptr: ap.add(r0 * lda + kb), ld: lda };
                    let t = Tile { k: depth, a, b: panel, ldb: width, out: out.at(r0, c0, w) };
                    S::rows_tile::<false>(&t, S::ROWS_H.min(rows.end - r0), w.div_ceil(S::LANES));
                }
            }
        }
    }
}

/// `C = epi(P^T U)` with P `k x m`, U `k x n`, on the calling thread (copied when their rows
/// are not contiguous; C and the mask need contiguous rows).
///
/// # Panics
/// If the CPU lacks `S`, shapes disagree, or C or the mask do not have unit column strides.
pub(super) fn at_b<S: Simd>(
    p: ArrayView2<'_, f32>,
    u: ArrayView2<'_, f32>,
    mut c: ArrayViewMut2<'_, f32>,
    epi: Epilogue<'_>,
) {
    assert!(S::available(), "the CPU lacks this kernel's instruction set");
    let ((k, m), (k2, n)) = (p.dim(), u.dim());
    let Some(base) = contiguous_out(m, k, k2, n, &mut c, &epi) else {
        return;
    };
    let (p, u) = (as_rows(p), as_rows(u));
    let (pp, ldp, up, ldu) = (p.as_ptr(), ld(&p.view()), u.as_ptr(), ld(&u.view()));
    let width = S::GRAD_V * S::LANES;
    // At least one depth block, so that k = 0 still writes C = epi(0).
    let blocks = k.div_ceil(GRAD_KC).max(1);
    for blk in 0..blocks {
        let (k0, last) = (blk * GRAD_KC, blk + 1 == blocks);
        let kc = GRAD_KC.min(k - k0);
        let out = base.block(blk == 0, last);
        for c0 in (0..n).step_by(width) {
            let w = width.min(n - c0);
            for r0 in (0..m).step_by(S::GRAD_H) {
                // SAFETY: the CPU has S; rows k0..k0+kc, columns r0.. of P and c0..c0+w of U
                // exist (the last vector loaded masked when partial), as do C's rows r0...
                unsafe {
                    let t = Tile {
                        k: kc,
                        a: KMajor { ptr: pp.add(k0 * ldp + r0), ld: ldp },
                        b: up.add(k0 * ldu + c0),
                        ldb: ldu,
                        out: out.at(r0, c0, w),
                    };
                    let (h, v) = (S::GRAD_H.min(m - r0), w.div_ceil(S::LANES));
                    if w % S::LANES == 0 { S::deep_tile::<false>(&t, h, v) } else { S::deep_tile::<true>(&t, h, v) }
                }
            }
        }
    }
}
