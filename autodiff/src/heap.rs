//! Keeping the memory a training step frees for the next step.
//!
//! A step's tape holds arrays of 131072 x 128 floats (67 MB). glibc's `malloc` serves every block over 32 MB with a
//! fresh `mmap` and unmaps it on free, so each step faulted in and zeroed all of its big arrays again: 12-15% of the
//! W4 step (`volsdf_step_plain`) ran in the kernel's page-fault path. [`keep_freed_memory`] makes `malloc` take big
//! blocks from its heap and keep freed pages there, so the next step reuses them: that step's median fell from 774
//! to 584 ms (three alternated rounds, AMD EPYC), at the price of the process's resident memory staying at its peak
//! rather than falling between steps.

/// Asks the C allocator to keep freed memory for reuse instead of returning it to the system; process-wide, so
/// it is for programs (the `nsr` command line, the benchmarks) to call once at start, not for libraries. Returns
/// whether the allocator took the settings (only glibc on Linux has them; elsewhere it is a no-op returning false).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes the allocator's thresholds; it is safe to call at any time. Without mmap,
        // glibc still falls back to it when the heap cannot grow.
        unsafe { libc::mallopt(libc::M_MMAP_MAX, 0) == 1 && libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX) == 1 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    false
}

#[cfg(test)]
mod tests {
    use super::keep_freed_memory;

    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_the_settings() {
        assert!(keep_freed_memory(), "mallopt refused M_MMAP_MAX = 0 or M_TRIM_THRESHOLD");
        // Still allocates beyond one of glibc's per-thread heaps (64 MB), by its mmap fallback, and frees it.
        let big = vec![1u8; 96 << 20];
        assert_eq!(big.iter().map(|&b| b as usize).sum::<usize>(), 96 << 20);
    }
}
