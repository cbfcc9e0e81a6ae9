//! The fused training step (`fused::step_forward` / `step_backward`) against the generic tape,
//! on this process's GEMM kernel (AVX-512 where the CPU has it); `fused_train_portable.rs`
//! runs the same cases on the portable kernel.

#[path = "fused_train_support/mod.rs"]
mod support;

/// Both paths compute the same f32 sums in different orders (row chunks, split GEMMs, the two
/// gradient terms added before one GEMM instead of after two). Each gradient entry sums at most
/// a few hundred rows of products carried through up to 4 layers; f32 rounding of such sums
/// grows like `sqrt(n) u` per sum (Higham, Accuracy and Stability, 3.6; u = 6e-8), about 1e-6
/// here, a few times that after the layers compound. Against the largest entry that stays
/// under 1e-5 (issue 3's tolerance), while a wrong term (a dropped skip, a mask, a transpose)
/// moves gradients by O(1).
const TOL: f32 = 1e-5;

#[test]
fn fused_step_matches_tape() {
    support::run_all(TOL);
}

#[test]
fn fused_step_matches_tape_over_many_parts() {
    // Three workers: rows split into parts of ~100, so every part boundary and partial sum is used.
    rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| support::run_all(TOL));
}
