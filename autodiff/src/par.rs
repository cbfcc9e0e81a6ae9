//! Splitting hot loops over the cores, with denormals flushed on every worker.

use crate::ftz::FtzGuard;
use std::ops::Range;

/// Below this many elements an elementwise op runs on the calling thread: spawning costs
/// more than the arithmetic (about 5 us of rayon overhead against ~1 ns per element).
pub const PAR_MIN_ELEMS: usize = 1 << 15;

/// Runs `f` over `0..n` split into contiguous ranges, one per rayon thread (at most), each
/// under an [`FtzGuard`]. Small `n` (below `min`) runs inline.
pub fn for_ranges(n: usize, min: usize, f: impl Fn(Range<usize>) + Sync) {
    let threads = rayon::current_num_threads().max(1);
    if n < min.max(2) || threads == 1 {
        let _g = FtzGuard::new();
        f(0..n);
        return;
    }
    let parts = threads.min(n.div_ceil(min.max(1))).max(1);
    let step = n.div_ceil(parts);
    rayon::scope(|s| {
        let f = &f;
        for p in 1..parts {
            let r = (p * step).min(n)..((p + 1) * step).min(n);
            if !r.is_empty() {
                s.spawn(move |_| {
                    let _g = FtzGuard::new();
                    f(r)
                });
            }
        }
        let _g = FtzGuard::new();
        f(0..step.min(n));
    });
}

/// A raw pointer that may be sent to worker threads which write disjoint ranges through it.
#[derive(Clone, Copy)]
pub(crate) struct SendPtr<T>(pub *mut T);
// SAFETY: users guarantee the ranges written through the pointer are disjoint.
unsafe impl<T> Send for SendPtr<T> {}
// SAFETY: as above.
unsafe impl<T> Sync for SendPtr<T> {}

impl<T> SendPtr<T> {
    /// The pointer (a method, so closures capture the whole `Send` wrapper).
    #[inline(always)]
    pub(crate) fn get(self) -> *mut T {
        self.0
    }
}
