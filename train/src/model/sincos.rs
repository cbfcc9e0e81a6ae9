//! Sines and cosines of many `f32` at once, vectorised, as accurate as libm.
//!
//! The harmonic encoding takes 12 of each per point; through libm's scalar `sinf` and `cosf`
//! they were 3% of a W2 training step. Here each is evaluated in `f64`: the argument reduced by
//! `pi/2` in three parts (Cody and Waite: the first two of 33 bits, so every product with a
//! quotient below 2^20 is exact), then Taylor series to `r^15` and `r^16` on `[-pi/4, pi/4]`
//! (truncation below 5e-17), and the result rounded once to `f32`. So each value is the
//! correctly rounded sine or cosine unless the exact value lies within ~2^-50 (relative) of a
//! tie between two `f32`. The loop has no branches and vectorises over the `f64` lanes;
//! arguments beyond 2^20 in size, and non-finite ones, take libm.

/// Largest argument size the reduction handles exactly.
const LIMIT: f32 = 1_048_576.0;
/// `pi/2 = P[0] + P[1] + P[2]` (to 2^-120), the first two with 33 significant bits.
const PIO2: [f64; 3] = [1.570_796_326_734_125_6, 6.077_100_506_303_966e-11, 2.022_266_248_795_950_6e-21];
/// Adding 1.5 * 2^52 rounds to an integer (ties to even) and leaves it in the low bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// `(-1)^k / (2k + 1)!`, k = 1..7.
const SIN: [f64; 7] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
];
/// `(-1)^k / (2k)!`, k = 1..8.
const COS: [f64; 8] = [
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `sin[i], cos[i] = sin(x[i]), cos(x[i])`.
///
/// # Panics
/// If the slices differ in length.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq", "x86_64+avx2+fma"))]
pub fn sin_cos_into(x: &[f32], sin: &mut [f32], cos: &mut [f32]) {
    assert!(sin.len() == x.len() && cos.len() == x.len(), "sin_cos_into: slice lengths differ");
    for ((&x, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        (*s, *c) = reduced(x);
    }
    for ((&x, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        if x.is_nan() || x.abs() > LIMIT {
            (*s, *c) = x.sin_cos();
        }
    }
}

/// Sine and cosine of `x` for `|x| <= LIMIT` (meaningless beyond).
#[inline(always)]
fn reduced(x: f32) -> (f32, f32) {
    let x = f64::from(x);
    let t = x * std::f64::consts::FRAC_2_PI + ROUNDER;
    let q = t - ROUNDER;
    let quadrant = t.to_bits();
    let r = (x - q * PIO2[0]) - q * PIO2[1] - q * PIO2[2];
    let r2 = r * r;
    let s = r + r * r2 * horner(&SIN, r2);
    let c = 1.0 + r2 * horner(&COS, r2);
    // x = q pi/2 + r: rotate by the quadrant (q mod 4, two's complement in the low bits).
    let (s, c) = if quadrant & 1 != 0 { (c, -s) } else { (s, c) };
    let (s, c) = if quadrant & 2 != 0 { (-s, -c) } else { (s, c) };
    (s as f32, c as f32)
}

/// `k[0] + y k[1] + y^2 k[2] + ...`.
#[inline(always)]
fn horner(k: &[f64], y: f64) -> f64 {
    k.iter().rev().fold(0.0, |acc, &k| acc * y + k)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Correctly rounded reference: libm's f64 sine and cosine (< 1 f64 ulp) rounded to f32.
    fn reference(x: f32) -> (f32, f32) {
        let (s, c) = f64::from(x).sin_cos();
        (s as f32, c as f32)
    }

    fn ulps(a: f32, b: f32) -> u32 {
        if a == b { 0 } else { (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs().min(u32::MAX as u64) as u32 }
    }

    /// Arguments the encoding meets (2^k times coordinates of a few units), multiples of pi/2
    /// and their neighbours (the reduction's hard cases), tiny values, and the libm fallback.
    #[test]
    fn agrees_with_correctly_rounded_values() {
        let mut x: Vec<f32> = (0..200_000).map(|i| (i as f32 - 100_000.0) * 3.1e-4).collect();
        for k in -40_000..40_000 {
            let m = k as f32 * std::f32::consts::FRAC_PI_2;
            x.extend([m, f32::from_bits(m.to_bits() + 1), f32::from_bits(m.to_bits().saturating_sub(1))]);
        }
        x.extend([0.0, -0.0, 1e-30, -3e-8, 1e-3, 123_456.79, -1_048_576.0, 3.0e6, -7.5e9, f32::MAX]);
        let (mut s, mut c) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        sin_cos_into(&x, &mut s, &mut c);
        let (mut off, mut worst_libm) = (0, 0);
        for ((&x, &s), &c) in x.iter().zip(&s).zip(&c) {
            let (rs, rc) = reference(x);
            if x.abs() <= LIMIT {
                off += usize::from(s != rs) + usize::from(c != rc);
            }
            let (ls, lc) = x.sin_cos();
            worst_libm = worst_libm.max(ulps(s, ls)).max(ulps(c, lc));
            assert!(ulps(s, rs) <= 1 && ulps(c, rc) <= 1, "sin_cos({x}) = ({s}, {c}), reference ({rs}, {rc})");
        }
        // A tie within 2^-50 is a 1-in-2^26 event per value; none among these 1.2 million.
        assert_eq!(off, 0, "values not correctly rounded");
        assert!(worst_libm <= 1, "{worst_libm} ulps from libm's sinf/cosf");
    }

    #[test]
    fn non_finite_arguments_give_libm_values() {
        let x = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
        let (mut s, mut c) = ([0.0; 3], [0.0; 3]);
        sin_cos_into(&x, &mut s, &mut c);
        assert!(s.iter().chain(&c).all(|v| v.is_nan()));
    }
}
