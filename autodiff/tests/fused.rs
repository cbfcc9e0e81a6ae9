//! The fused inference path against the generic tape, on every kernel this CPU can run (each
//! selected explicitly), over 1, 3 and the default number of threads.

#[path = "fused_forward_support/mod.rs"]
mod support;

use nsr_autodiff::gemm::Kernel;

fn kernels() -> impl Iterator<Item = Kernel> {
    Kernel::ALL.into_iter().filter(|k| k.available())
}

#[test]
fn fused_mlp_matches_tape() {
    kernels().for_each(support::forward_matches_tape);
}

#[test]
fn fused_mlp_matches_tape_on_one_and_three_workers() {
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        kernels().for_each(|k| pool.install(|| support::forward_matches_tape(k)));
    }
}
