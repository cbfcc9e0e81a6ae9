//! The fused training step and inference path on the portable GEMM kernel (`NSR_GEMM=portable`, the path CPUs
//! without AVX-512 take) against the generic tape on the same kernel.

#[path = "fused_forward_support/mod.rs"]
mod forward_support;
#[path = "fused_train_support/mod.rs"]
mod support;

/// As in `fused_train.rs`: summation-order differences only.
const TOL: f32 = 1e-5;

#[test]
fn portable_fused_step_matches_tape() {
    // SAFETY: the only test in this binary sets the variable before any thread reads it (the
    // kernel choice is read once, on the first GEMM).
    unsafe { std::env::set_var("NSR_GEMM", "portable") };
    assert_eq!(nsr_autodiff::gemm::kernel(), nsr_autodiff::gemm::Kernel::Portable);
    support::run_all(TOL);
    forward_support::forward_matches_tape();
    for threads in [1, 3] {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| support::run_all(TOL));
    }
}
