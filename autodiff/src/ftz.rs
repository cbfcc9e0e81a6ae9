//! Flush-to-zero / denormals-are-zero for the duration of a hot loop.
//!
//! Denormal floats take a slow microcode path on x86 (PyTorch's W2 step runs 2.5x slower
//! without FTZ on this machine). Training values that decay towards zero (ReLU networks,
//! `exp(-100 |d|)`) produce them, so the kernels set MXCSR's FTZ and DAZ bits while they run
//! and restore the caller's bits afterwards. Results differ from IEEE only for values below
//! `f32::MIN_POSITIVE` (1.2e-38), far under any tolerance in this toolkit.

/// Sets FTZ+DAZ on the current thread until dropped (a no-op off x86-64).
pub struct FtzGuard {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);

impl FtzGuard {
    /// Saves MXCSR and turns on flush-to-zero and denormals-are-zero.
    #[inline]
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let saved = read_mxcsr();
            if saved & FTZ_DAZ != FTZ_DAZ {
                write_mxcsr(saved | FTZ_DAZ);
            }
            FtzGuard { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        FtzGuard {}
    }
}

impl Drop for FtzGuard {
    #[inline]
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if self.saved & FTZ_DAZ != FTZ_DAZ {
            write_mxcsr(self.saved);
        }
    }
}

/// Current MXCSR of this thread.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn read_mxcsr() -> u32 {
    let mut v: u32 = 0;
    // SAFETY: stmxcsr stores the 32-bit control register into the pointed-to u32.
    unsafe { std::arch::asm!("stmxcsr [{}]", in(reg) &mut v, options(nostack, preserves_flags)) };
    v
}

#[cfg(target_arch = "x86_64")]
#[inline]
fn write_mxcsr(v: u32) {
    // SAFETY: ldmxcsr loads a valid MXCSR value (bits from a previous stmxcsr, plus FTZ/DAZ).
    unsafe { std::arch::asm!("ldmxcsr [{}]", in(reg) &v, options(nostack, readonly, preserves_flags)) };
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    #[test]
    fn guard_flushes_and_restores() {
        let before = read_mxcsr();
        let tiny = std::hint::black_box(f32::MIN_POSITIVE);
        {
            let _g = FtzGuard::new();
            assert_eq!(read_mxcsr() & FTZ_DAZ, FTZ_DAZ);
            // Half the smallest normal is a denormal; with FTZ the product flushes to zero.
            assert_eq!(std::hint::black_box(tiny) * std::hint::black_box(0.5f32), 0.0);
        }
        assert_eq!(read_mxcsr(), before);
        assert!(std::hint::black_box(tiny) * std::hint::black_box(0.5f32) > 0.0);
    }
}
