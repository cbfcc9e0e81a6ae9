//! The fused training step and inference path on the portable GEMM kernel (the path CPUs
//! without a SIMD kernel take) against the generic tape on the same kernel (`NSR_GEMM=portable`,
//! since the tape's summation order must be the portable one for the ReLU masks to agree).

#[path = "fused_forward_support/mod.rs"]
mod forward_support;
#[path = "fused_train_support/mod.rs"]
mod support;

use nsr_autodiff::gemm::{self, Kernel};

/// As in `fused_train.rs`: summation-order differences only.
const TOL: f32 = 1e-5;

#[test]
fn portable_fused_step_matches_tape() {
    // SAFETY: the only test in this binary sets the variable before any thread reads it (the
    // kernel choice is read once, on the first GEMM).
    unsafe { std::env::set_var("NSR_GEMM", "portable") };
    assert_eq!(gemm::kernel(), Kernel::Portable);
    assert_eq!(support::kernels_like_tape(), [Kernel::Portable]);
    support::run_all(Kernel::Portable, TOL);
    forward_support::forward_matches_tape(Kernel::Portable);
    for threads in [1, 3] {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| support::run_all(Kernel::Portable, TOL));
    }
}
