//! AVX2 + FMA (AMD Zen 1-3, Intel Haswell and later): 16 ymm registers of 8 floats, edge
//! lanes by `vmaskmovps`.
//!
//! With 16 registers a tile of `H x V` vectors needs `H V` accumulators, `V` for the row of B
//! and one for the broadcast of A: `H V + V + 1 <= 16`. All three operations use 6 x 16 (12
//! accumulators, 15 registers; 2 loads and 6 broadcasts per 12 FMAs, and a 128-wide layer is 8
//! whole panels). 4 x 24 (12 accumulators, 16 registers, 7 loads per 12 FMAs) measured far
//! slower: 65 against 93 GFLOP/s on the row product, 63 against 86 on `at_b` (128 x 128 x 128,
//! one thread, an AVX-512 Xeon running AVX2 code). Row blocks that keep A in L1 across the 8
//! panels, and a depth loop unrolled by two, measured no different.
//!
//! This core's peak is 2 FMAs of 8 lanes per cycle, half AVX-512's: a loop of independent FMAs
//! runs at 110 GFLOP/s in ymm and 210 in zmm here. The row product reaches about 87% of that
//! (96 GFLOP/s, AVX-512's 75%: 172), `at_b` 80% (88; AVX-512 143), the general kernel 87% at
//! 4096 x 128 x 128 (96; AVX-512 165).

use super::simd::{Simd, isa_tiles, simd_ops};
use std::arch::x86_64::*;

/// The AVX2 and FMA instruction sets.
#[derive(Clone, Copy)]
pub(super) struct Avx2;

isa_tiles!(@fns Avx2, "avx2,fma");

// SAFETY: every operation is one AVX/AVX2/FMA instruction on the lanes it names (masked ones
// touch only the lanes of their mask), called only when `available()` (the drivers assert it).
unsafe impl Simd for Avx2 {
    type V = __m256;
    type Mask = __m256i;
    const LANES: usize = 8;
    const ROWS_H: usize = 6;
    const ROWS_V: usize = 2;
    const GEMM_H: usize = 6;
    const GEMM_V: usize = 2;
    const GRAD_H: usize = 6;
    const GRAD_V: usize = 2;
    const DOT_H: usize = 2;
    const DOT_O: usize = 3;

    fn available() -> bool {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }

    isa_tiles!("avx2,fma", rows: [6 5 4 3 2 1] x [2 1], deep: [6 5 4 3 2 1] x [2 1], dot: [2 1] x [3 2 1] by 2);

    simd_ops! {
        zero() = _mm256_setzero_ps(),
        splat(x) = _mm256_set1_ps(x),
        load(p) = _mm256_loadu_ps(p),
        load_masked(p, m) = _mm256_maskload_ps(p, m),
        store(p, v) = _mm256_storeu_ps(p, v),
        store_masked(p, m, v) = _mm256_maskstore_ps(p, m, v),
        // Lane i is live when i < live (its sign bit set, as maskload and maskstore read it).
        mask(live) = _mm256_cmpgt_epi32(_mm256_set1_epi32(live as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)),
        fmadd(a, b, c) = _mm256_fmadd_ps(a, b, c),
        add(a, b) = _mm256_add_ps(a, b),
        mul(a, b) = _mm256_mul_ps(a, b),
        // maxps returns its second operand when either is NaN.
        relu(a) = _mm256_max_ps(a, _mm256_setzero_ps()),
        keep_positive(h, r) = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(h, _mm256_setzero_ps()), r),
        sum_halves(v) = sum_halves_256(v),
    }
}

/// The lanes of `v` summed by halves (lane `i` plus lane `i + 4`, then `i + 2`, then `i + 1`):
/// [`Simd::sum_halves`] of both kernels.
///
/// # Safety
/// The CPU has AVX.
#[inline(always)]
pub(super) unsafe fn sum_halves_256(v: __m256) -> f32 {
    // SAFETY: as the caller guarantees.
    unsafe {
        let q = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
        let d = _mm_add_ps(q, _mm_movehl_ps(q, q));
        _mm_cvtss_f32(_mm_add_ss(d, _mm_shuffle_ps::<0b01>(d, d)))
    }
}
