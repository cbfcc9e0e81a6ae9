//! The ReLU MLP op on the portable GEMM kernel (the path CPUs without a SIMD kernel take)
//! against the op-by-op tape on the same kernel (`NSR_GEMM=portable`, since the tape's
//! summation order must be the portable one for the ReLU masks to agree), over the default,
//! 1 and 2 threads.

#[path = "relu_mlp_support/mod.rs"]
mod support;

use nsr_autodiff::gemm::{self, Kernel};

#[test]
fn portable_op_matches_tape() {
    // SAFETY: the only test in this binary sets the variable before any thread reads it (the
    // kernel choice is read once, on the first GEMM).
    unsafe { std::env::set_var("NSR_GEMM", "portable") };
    assert_eq!(gemm::kernel(), Kernel::Portable);
    assert_eq!(support::kernels_like_tape(), [Kernel::Portable]);
    support::run_all(Kernel::Portable);
    for threads in [1, 2] {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| support::run_all(Kernel::Portable));
    }
}
