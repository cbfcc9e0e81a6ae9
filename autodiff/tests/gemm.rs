//! The f32 GEMM kernels against an f64 reference on awkward shapes and layouts.

use ndarray::{Array2, ShapeBuilder, s};
use nsr_autodiff::gemm;

fn fill(shape: (usize, usize), seed: u32) -> Array2<f32> {
    let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    Array2::from_shape_simple_fn(shape, || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state % 2001) as f32 / 1000.0 - 1.0
    })
}

/// A GEMM entry point under test.
type Kernel = dyn Fn(f32, ndarray::ArrayView2<f32>, ndarray::ArrayView2<f32>, f32, ndarray::ArrayViewMut2<f32>);

/// Checks `C = alpha op(A) op(B) + beta C0` elementwise against the f64 product, within the
/// classical bound `|err| <= gamma_k sum |a||b| + u |beta c|` with `gamma_k = k u / (1 - k u)`,
/// u = 2^-24 (Higham, Accuracy and Stability, 3.5), doubled for the alpha scaling.
fn check(kernel: &Kernel, m: usize, k: usize, n: usize, ta: bool, tb: bool, beta: f32) {
    let a_store = if ta { fill((k, m), 1) } else { fill((m, k), 1) };
    let b_store = if tb { fill((n, k), 2) } else { fill((k, n), 2) };
    let a = if ta { a_store.t() } else { a_store.view() };
    let b = if tb { b_store.t() } else { b_store.view() };
    let c0 = fill((m, n), 3);
    let mut c = c0.clone();
    let alpha = 0.75f32;
    kernel(alpha, a, b, beta, c.view_mut());
    let u = f64::from(f32::EPSILON) / 2.0;
    let gamma = (k + 2) as f64 * u / (1.0 - (k + 2) as f64 * u);
    for i in 0..m {
        for j in 0..n {
            let (mut exact, mut mag) = (0.0f64, 0.0f64);
            for q in 0..k {
                let p = f64::from(a[[i, q]]) * f64::from(b[[q, j]]);
                exact += p;
                mag += p.abs();
            }
            let expect = f64::from(alpha) * exact + f64::from(beta) * f64::from(c0[[i, j]]);
            let bound =
                2.0 * gamma * (f64::from(alpha) * mag + f64::from(beta).abs() * f64::from(c0[[i, j]]).abs()) + 1e-30;
            let err = (f64::from(c[[i, j]]) - expect).abs();
            assert!(err <= bound, "{m}x{k}x{n} ta={ta} tb={tb} beta={beta}: C[{i},{j}] err {err:e} > {bound:e}");
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
fn avx512_matches_reference_on_edges_and_transposes() {
    if !gemm::avx512::available() {
        eprintln!("no AVX-512 on this CPU; kernel not exercised");
        return;
    }
    // Shapes straddle MR = 12, NR = 32, KC = 256 and the parallel threshold.
    for &(m, k, n) in &[(1, 1, 1), (13, 7, 33), (12, 27, 128), (100, 128, 128), (37, 300, 65), (257, 513, 31)] {
        for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
            for beta in [0.0, 1.0, -0.5] {
                check(&gemm::avx512::sgemm, m, k, n, ta, tb, beta);
            }
        }
    }
    // The weight-gradient shape: long reduction (several KC blocks), split over threads.
    check(&gemm::avx512::sgemm, 128, 1000, 128, true, false, 0.0);
}

#[test]
fn portable_matches_reference() {
    check(&gemm::sgemm_portable, 37, 300, 65, true, false, 0.5);
    check(&gemm::sgemm, 37, 300, 65, false, true, 0.0);
}

#[cfg(target_arch = "x86_64")]
#[test]
fn avx512_writes_into_strided_and_column_major_outputs() {
    if !gemm::avx512::available() {
        return;
    }
    let a = fill((20, 9), 4);
    let b = fill((9, 40), 5);
    let expect = a.dot(&b);
    let mut big = Array2::<f32>::zeros((20, 50));
    gemm::avx512::sgemm(1.0, a.view(), b.view(), 0.0, big.slice_mut(s![.., 5..45]));
    let mut colmajor = Array2::<f32>::zeros((20, 40).f());
    gemm::avx512::sgemm(1.0, a.view(), b.view(), 0.0, colmajor.view_mut());
    for ((x, y), z) in big.slice(s![.., 5..45]).iter().zip(colmajor.iter()).zip(expect.iter()) {
        assert!((x - z).abs() < 1e-5 && (y - z).abs() < 1e-5);
    }
    assert!(big.slice(s![.., ..5]).iter().all(|&v| v == 0.0), "columns outside the view untouched");
}

#[cfg(target_arch = "x86_64")]
#[test]
fn avx512_epilogue_matches_portable() {
    if !gemm::avx512::available() {
        return;
    }
    // Depth 300 spans two KC blocks: the epilogue must be applied once, after the last.
    for &(m, k, n) in &[(13, 27, 33), (40, 300, 128)] {
        let a = fill((m, k), 6);
        let b = fill((k, n), 7);
        let bias: Vec<f32> = (0..n).map(|j| (j as f32 - 16.0) * 0.05).collect();
        for relu in [false, true] {
            let mut fused = Array2::<f32>::zeros((m, n));
            gemm::sgemm_bias_act(a.view(), b.view(), &bias, relu, fused.view_mut());
            let mut plain = Array2::<f32>::zeros((m, n));
            gemm::gemm_bias_act_portable(a.view(), b.view(), &bias, relu, plain.view_mut());
            // Same products, different summation order: within gamma_k of sum |a||b| <= k.
            let tol = 2.0 * (k as f32) * f32::EPSILON * k as f32;
            let err = fused.iter().zip(plain.iter()).fold(0.0f32, |e, (x, y)| e.max((x - y).abs()));
            assert!(err <= tol, "{m}x{k}x{n} relu={relu}: {err}");
            if relu {
                assert!(fused.iter().all(|&v| v >= 0.0));
            }
        }
    }
}
