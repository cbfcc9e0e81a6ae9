//! What the fused-step and MLP-op comparisons share: the kernels to compare against the tape,
//! and deterministic data.

use ndarray::Array2;
use nsr_autodiff::gemm::Kernel;

/// The kernels this CPU can run that round like the process's kernel (which the tape uses):
/// every SIMD kernel when that is one, else the portable kernel alone.
pub fn kernels_like_tape() -> Vec<Kernel> {
    let simd = |k: Kernel| k != Kernel::Portable;
    let tape = nsr_autodiff::gemm::kernel();
    let kernels: Vec<Kernel> = Kernel::ALL.into_iter().filter(|&k| k.available() && simd(k) == simd(tape)).collect();
    eprintln!("tape on {tape}; compared on {kernels:?}");
    kernels
}

/// Deterministic data (xorshift), so failures reproduce.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
    }
    pub fn array(&mut self, shape: (usize, usize), lo: f32, hi: f32) -> Array2<f32> {
        Array2::from_shape_simple_fn(shape, || self.uniform(lo, hi))
    }
}
