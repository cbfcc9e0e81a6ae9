//! The fused training step against the generic tape, on every SIMD kernel this CPU can run
//! (each selected explicitly; the tape on the process's kernel), over 1, 3 and the default
//! number of threads; `fused_train_portable.rs` runs the same cases on the portable kernel.

#[path = "fused_train_support/mod.rs"]
mod support;

/// Both paths compute the same f32 sums in different orders (row chunks and parts, the two
/// gradient terms added before one GEMM instead of after two, a 16-lane dot product for the
/// output layer). Each gradient entry sums at most ~2100 rows of products carried through up
/// to 4 layers; f32 rounding of such sums grows like `sqrt(n) u` of the summed magnitudes
/// (Higham, Accuracy and Stability, 3.6; u = 6e-8), about 3e-6 here. Measured against the
/// largest gradient entry (norm-wise) the differences are below 2e-6, so issue 3's 1e-5 holds
/// with margin, while a wrong term (a dropped skip, bias, mask or transpose) moves gradients by
/// O(1) of their size.
const TOL: f32 = 1e-5;

#[test]
fn fused_step_matches_tape() {
    for kernel in support::kernels_like_tape() {
        support::run_all(kernel, TOL);
    }
}

#[test]
fn fused_step_matches_tape_on_one_and_three_workers() {
    // One worker: few, long parts (chunk boundaries inside a part); three: many short parts.
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for kernel in support::kernels_like_tape() {
            pool.install(|| support::run_all(kernel, TOL));
        }
    }
}
