//! AVX-512F: 32 zmm registers of 16 floats, edge lanes by mask registers.
//!
//! Tile shapes (measured alone, one thread, data in L2):
//! - general kernel on a packed A (transposed or strided) 12 x 32: 24 accumulators, two FMAs
//!   per broadcast of the packed A; on an A with contiguous rows it uses the row tile;
//! - `rows_packed` 6 x 64 (four zmm, panels 64 wide): loads 10 vectors per 24 FMAs where
//!   12 x 32 loads 14, needs 6 row pointers of A where 12 spill into a chain of address
//!   additions, and reads each row of A twice per 128 columns, not 4 times (160-168 GFLOP/s
//!   against 144-153);
//! - `at_b` 12 x 32 (P is broadcast from one contiguous row, so 12 rows need one pointer;
//!   6 x 64 measured 4% slower).

use super::avx2::sum_halves_256;
use super::simd::{Simd, isa_tiles, simd_ops};
use std::arch::x86_64::*;

/// The AVX-512F instruction set.
#[derive(Clone, Copy)]
pub(super) struct Avx512;

isa_tiles!(@fns Avx512, "avx512f");

// SAFETY: every operation is one AVX-512F instruction on the lanes it names, called only when
// `available()` (the drivers assert it).
unsafe impl Simd for Avx512 {
    type V = __m512;
    type Mask = __mmask16;
    const LANES: usize = 16;
    const ROWS_H: usize = 6;
    const ROWS_V: usize = 4;
    const GEMM_H: usize = 12;
    const GEMM_V: usize = 2;
    const GRAD_H: usize = 12;
    const GRAD_V: usize = 2;
    const DOT_H: usize = 4;
    const DOT_O: usize = 4;

    fn available() -> bool {
        is_x86_feature_detected!("avx512f")
    }

    isa_tiles!(
        "avx512f",
        rows: [6 5 4 3 2 1] x [4 3 2 1],
        deep: [12 11 10 9 8 7 6 5 4 3 2 1] x [2 1],
        dot: [4 3 2 1] x [4 3 2 1] by 1
    );

    simd_ops! {
        zero() = _mm512_setzero_ps(),
        splat(x) = _mm512_set1_ps(x),
        load(p) = _mm512_loadu_ps(p),
        load_masked(p, m) = _mm512_maskz_loadu_ps(m, p),
        store(p, v) = _mm512_storeu_ps(p, v),
        store_masked(p, m, v) = _mm512_mask_storeu_ps(p, m, v),
        mask(live) = ((1u32 << live) - 1) as __mmask16,
        fmadd(a, b, c) = _mm512_fmadd_ps(a, b, c),
        add(a, b) = _mm512_add_ps(a, b),
        mul(a, b) = _mm512_mul_ps(a, b),
        // maxps returns its second operand when either is NaN.
        relu(a) = _mm512_max_ps(a, _mm512_setzero_ps()),
        keep_positive(h, r) = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask::<_CMP_GT_OQ>(h, _mm512_setzero_ps()), r),
        // The upper 256 bits onto the lower (an f64 extract: f32x8 needs AVX-512DQ), then AVX2's.
        sum_halves(v) = sum_halves_256(_mm256_add_ps(
            _mm512_castps512_ps256(v),
            _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v))),
        )),
    }
}
