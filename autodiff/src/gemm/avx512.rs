//! An AVX-512 single-precision GEMM tuned for the toolkit's shapes (thousands of points by
//! K <= 128 by N = 128), multi-threaded over rows.
//!
//! Layout follows the BLIS scheme: B is packed once into `KC x NR` micro-panels (kept in L1
//! while a packed `MC x KC` block of A sits in L2), and a `MR x NR = 12 x 32` micro-kernel keeps
//! 24 zmm accumulators live, issuing two FMAs per broadcast of A. Edges use AVX-512 masks
//! instead of scalar clean-up loops. f32 arithmetic throughout (no bf16): results equal a naive
//! loop up to summation order.

use crate::par::{SendPtr, for_ranges};
use ndarray::{ArrayView2, ArrayViewMut2};
use std::arch::x86_64::*;
use std::cell::RefCell;

/// Rows of the micro-tile.
pub const MR: usize = 12;
/// Columns of the micro-tile (two zmm registers).
pub const NR: usize = 32;
/// Depth of one packed block; 256 x 32 floats of B (32 KiB) fit the 48 KiB L1.
pub const KC: usize = 256;
/// Most rows of A packed at once (120 x 256 floats = 120 KiB, well inside the 2 MiB L2).
const MC_MAX: usize = 120;
/// Below this many multiply-adds the call runs on one thread (a fork costs ~5-10 us).
const PAR_MIN_FLOPS: usize = 1 << 19;

thread_local! {
    static PACK_A: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
    static PACK_B: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Whether this CPU can run the kernel.
pub fn available() -> bool {
    is_x86_feature_detected!("avx512f")
}

/// `C = alpha A B + beta C`.
///
/// # Panics
/// If the CPU lacks AVX-512F ([`available`]) or the shapes disagree.
pub fn sgemm(alpha: f32, a: ArrayView2<'_, f32>, b: ArrayView2<'_, f32>, beta: f32, c: ArrayViewMut2<'_, f32>) {
    sgemm_ex(alpha, a, b, beta, c, Epilogue::default(), true)
}

/// What the kernel applies to each finished tile before storing it: `C = act(C + bias)`,
/// folded into the GEMM so a linear layer costs one pass over its output.
#[derive(Clone, Copy, Default)]
pub struct Epilogue<'a> {
    /// A row added to every row of C (length n).
    pub bias: Option<&'a [f32]>,
    /// Apply `max(., 0)` after the bias.
    pub relu: bool,
}

/// [`sgemm`] with an [`Epilogue`], optionally restricted to the calling thread (for callers
/// that already split work over the cores).
///
/// # Panics
/// If the CPU lacks AVX-512F, the shapes disagree, or the bias length is not n.
pub fn sgemm_ex(
    alpha: f32,
    a: ArrayView2<'_, f32>,
    b: ArrayView2<'_, f32>,
    beta: f32,
    mut c: ArrayViewMut2<'_, f32>,
    epi: Epilogue<'_>,
    parallel: bool,
) {
    assert!(available(), "AVX-512F not available");
    let (m, k) = a.dim();
    let (k2, n) = b.dim();
    assert_eq!(k, k2, "inner dimensions differ");
    assert_eq!(c.dim(), (m, n), "output shape");
    if m == 0 || n == 0 {
        return;
    }
    if let Some(bias) = epi.bias {
        assert_eq!(bias.len(), n, "bias length");
    }
    if k == 0 || alpha == 0.0 || c.strides()[1] != 1 || c.strides()[0] < 0 {
        // Degenerate or rare layouts: compute into a row-major temporary and fold it in.
        let mut tmp = ndarray::Array2::<f32>::zeros((m, n));
        if k > 0 && alpha != 0.0 {
            sgemm_ex(alpha, a, b, 0.0, tmp.view_mut(), Epilogue::default(), parallel);
        }
        ndarray::Zip::from(&mut c).and(&tmp).for_each(|c, &t| *c = if beta == 0.0 { t } else { beta * *c + t });
        ndarray::Zip::indexed(&mut c).for_each(|(_, j), v| {
            let x = *v + epi.bias.map_or(0.0, |b| b[j]);
            *v = if epi.relu { x.max(0.0) } else { x };
        });
        return;
    }
    if beta != 0.0 && beta != 1.0 {
        c.map_inplace(|v| *v *= beta);
    }
    let overwrite = beta == 0.0;
    PACK_B.with(|pb| {
        let mut pb = pb.borrow_mut();
        let panels = n.div_ceil(NR);
        pb.resize(k * panels * NR, 0.0);
        pack_b(&b, &mut pb);
        let ldc = c.strides()[0] as usize;
        let cptr = SendPtr(c.as_mut_ptr());
        let bp: &[f32] = &pb;
        let serial = !parallel || m * n * k < PAR_MIN_FLOPS;
        let threads = if serial { 1 } else { rayon::current_num_threads().max(1) };
        let mc = MC_MAX.min(m.div_ceil(threads).div_ceil(MR) * MR);
        let blocks = m.div_ceil(mc);
        let run = |range: std::ops::Range<usize>| {
            PACK_A.with(|pa| {
                let mut pa = pa.borrow_mut();
                pa.resize(mc * KC.min(k), 0.0);
                for blk in range {
                    let r0 = blk * mc;
                    let rows = mc.min(m - r0);
                    // SAFETY: each block writes only rows r0..r0+rows of C, disjoint across tasks.
                    unsafe { block(alpha, &a, r0, rows, k, n, bp, &mut pa, cptr.get(), ldc, overwrite, epi) };
                }
            });
        };
        if serial {
            let _g = crate::ftz::FtzGuard::new();
            run(0..blocks);
        } else {
            for_ranges(blocks, 1, run);
        }
    });
}

/// Packs B (k x n) into `[k block][panel][kk][NR]`, zero-padding the last panel.
fn pack_b(b: &ArrayView2<'_, f32>, out: &mut [f32]) {
    let (k, n) = b.dim();
    let panels = n.div_ceil(NR);
    for kb in (0..k).step_by(KC) {
        let kc = KC.min(k - kb);
        let base = kb * panels * NR;
        for p in 0..panels {
            let c0 = p * NR;
            let w = NR.min(n - c0);
            let dst = &mut out[base + p * kc * NR..base + (p + 1) * kc * NR];
            for kk in 0..kc {
                let row = b.row(kb + kk);
                let d = &mut dst[kk * NR..(kk + 1) * NR];
                match row.as_slice() {
                    Some(s) => d[..w].copy_from_slice(&s[c0..c0 + w]),
                    None => d[..w].iter_mut().zip(row.iter().skip(c0)).for_each(|(d, &s)| *d = s),
                }
                d[w..].fill(0.0);
            }
        }
    }
}

/// Packs rows `r0..r0+rows`, depths `k0..k0+kc` of A into `[micro-panel][kk][MR]`.
fn pack_a(a: &ArrayView2<'_, f32>, r0: usize, rows: usize, k0: usize, kc: usize, out: &mut [f32]) {
    let micro = rows.div_ceil(MR);
    let (rs, cs) = (a.strides()[0], a.strides()[1]);
    let base = a.as_ptr();
    for mp in 0..micro {
        let dst = &mut out[mp * kc * MR..(mp + 1) * kc * MR];
        let h = MR.min(rows - mp * MR);
        for i in 0..MR {
            if i < h {
                let r = (r0 + mp * MR + i) as isize;
                for kk in 0..kc {
                    // SAFETY: (r, k0 + kk) is inside A, so the strided offset is in bounds.
                    dst[kk * MR + i] = unsafe { *base.offset(r * rs + (k0 + kk) as isize * cs) };
                }
            } else {
                for kk in 0..kc {
                    dst[kk * MR + i] = 0.0;
                }
            }
        }
    }
}

/// One block of rows of C against all of B.
///
/// # Safety
/// `c` must point at a row-major C with row stride `ldc` holding rows `r0..r0+rows`; the CPU
/// must have AVX-512F.
#[allow(clippy::too_many_arguments)]
unsafe fn block(
    alpha: f32,
    a: &ArrayView2<'_, f32>,
    r0: usize,
    rows: usize,
    k: usize,
    n: usize,
    bp: &[f32],
    pa: &mut [f32],
    c: *mut f32,
    ldc: usize,
    overwrite: bool,
    epi: Epilogue<'_>,
) {
    let panels = n.div_ceil(NR);
    let micro = rows.div_ceil(MR);
    for kb in (0..k).step_by(KC) {
        let kc = KC.min(k - kb);
        pack_a(a, r0, rows, kb, kc, pa);
        let first = kb == 0 && overwrite;
        let last = kb + kc == k;
        for p in 0..panels {
            let c0 = p * NR;
            let w = NR.min(n - c0);
            let m0 = if w >= 16 { 0xFFFF } else { (1u32 << w) as u16 - 1 };
            let m1 = if w >= 32 {
                0xFFFF
            } else if w > 16 {
                (1u32 << (w - 16)) as u16 - 1
            } else {
                0
            };
            let bpp = bp[kb * panels * NR + p * kc * NR..].as_ptr();
            let tail = last.then_some(Tail { bias: epi.bias.map(|b| b[c0..].as_ptr()), relu: epi.relu });
            for mp in 0..micro {
                let h = MR.min(rows - mp * MR);
                // SAFETY: the caller guarantees C's rows; masks keep stores inside column n.
                unsafe {
                    let cp = c.add((r0 + mp * MR) * ldc + c0);
                    kernel(kc, pa[mp * kc * MR..].as_ptr(), bpp, cp, ldc, h, m0, m1, alpha, first, tail);
                }
            }
        }
    }
}

/// The epilogue as the kernel sees it, for the last depth block only.
#[derive(Clone, Copy)]
struct Tail {
    bias: Option<*const f32>,
    relu: bool,
}

/// The 12 x 32 micro-kernel: `C[0..h, 0..32] (=|+=) alpha * Ap^T Bp` over depth `kc`.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel(
    kc: usize,
    ap: *const f32,
    bp: *const f32,
    c: *mut f32,
    ldc: usize,
    h: usize,
    m0: __mmask16,
    m1: __mmask16,
    alpha: f32,
    overwrite: bool,
    tail: Option<Tail>,
) {
    let mut acc = [[_mm512_setzero_ps(); 2]; MR];
    let mut ap = ap;
    let mut bp = bp;
    for _ in 0..kc {
        // SAFETY: packed panels hold kc * NR floats of B and kc * MR floats of A.
        unsafe {
            let b0 = _mm512_loadu_ps(bp);
            let b1 = _mm512_loadu_ps(bp.add(16));
            for (i, acc) in acc.iter_mut().enumerate() {
                let a = _mm512_set1_ps(*ap.add(i));
                acc[0] = _mm512_fmadd_ps(a, b0, acc[0]);
                acc[1] = _mm512_fmadd_ps(a, b1, acc[1]);
            }
            ap = ap.add(MR);
            bp = bp.add(NR);
        }
    }
    let va = _mm512_set1_ps(alpha);
    let zero = _mm512_setzero_ps();
    // SAFETY: the bias row has n entries and the masks stop at column n.
    let (bias0, bias1) = match tail.and_then(|t| t.bias) {
        Some(b) => unsafe { (_mm512_maskz_loadu_ps(m0, b), _mm512_maskz_loadu_ps(m1, b.add(16))) },
        None => (zero, zero),
    };
    let relu = tail.is_some_and(|t| t.relu);
    for (i, acc) in acc.iter().enumerate() {
        if i < h {
            // SAFETY: row i < h exists in C; masks limit the columns.
            unsafe {
                let p = c.add(i * ldc);
                let mut r0 = _mm512_mul_ps(acc[0], va);
                let mut r1 = _mm512_mul_ps(acc[1], va);
                if !overwrite {
                    r0 = _mm512_add_ps(r0, _mm512_maskz_loadu_ps(m0, p));
                    r1 = _mm512_add_ps(r1, _mm512_maskz_loadu_ps(m1, p.add(16)));
                }
                if tail.is_some() {
                    r0 = _mm512_add_ps(r0, bias0);
                    r1 = _mm512_add_ps(r1, bias1);
                    if relu {
                        r0 = _mm512_max_ps(r0, zero);
                        r1 = _mm512_max_ps(r1, zero);
                    }
                }
                _mm512_mask_storeu_ps(p, m0, r0);
                _mm512_mask_storeu_ps(p.add(16), m1, r1);
            }
        }
    }
}
