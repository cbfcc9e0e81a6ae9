//! B operands packed into column panels: once per weight for [`Kernel::rows_packed`], once
//! per call for the general kernel.

use super::Kernel;
use ndarray::{ArrayView2, s};

/// A `k x n` matrix packed for one kernel's [`Kernel::rows_packed`]: column panels as wide as
/// that kernel's register tile, `[panel][k][width]`, zero padded, so the tile loads B with
/// plain aligned-size loads from one contiguous stream; for the portable kernel, a row-major
/// copy (one panel `n` wide). Pack a weight once per step, not once per chunk.
pub struct Packed {
    pub(super) kernel: Kernel,
    pub(super) k: usize,
    pub(super) n: usize,
    pub(super) width: usize,
    data: Aligned,
}

impl Packed {
    /// Packs `b` (any layout) for `kernel`, panels `width` wide (`n` for a row-major copy).
    pub(super) fn new(kernel: Kernel, b: ArrayView2<'_, f32>, width: usize) -> Packed {
        let (k, n) = b.dim();
        let width = width.max(1);
        let mut data = Aligned::default();
        pack_panels(&b, width, k.max(1), &mut data);
        Packed { kernel, k, n, width, data }
    }

    /// The packed floats.
    pub(super) fn data(&self) -> &[f32] {
        self.data.get()
    }

    /// The kernel it was packed for.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// `(k, n)`.
    pub fn dim(&self) -> (usize, usize) {
        (self.k, self.n)
    }

    /// The matrix as it was, row-major (only a portable packing is laid out so).
    pub(super) fn row_major(&self) -> ArrayView2<'_, f32> {
        assert!(self.width == self.n || self.n == 0, "a row-major packing");
        ArrayView2::from_shape((self.k, self.n), &self.data()[..self.k * self.n]).expect("k x n floats")
    }
}

/// Packs `b` (`k x n`, any layout) into `out` as `[depth block][panel][kk][width]`: depth
/// blocks of `kc` rows, in each `n / width` (rounded up) panels of `kc x width` floats, the
/// columns past n zero.
pub(super) fn pack_panels(b: &ArrayView2<'_, f32>, width: usize, kc: usize, out: &mut Aligned) {
    let (k, n) = b.dim();
    let panels = n.div_ceil(width);
    // Every float is written below (the columns past n as zeros), so the buffer is not cleared
    // first: for the weight gradients' B (4096 x 128) that was a second 2 MiB of stores.
    let out = out.resize(k * panels * width);
    for (kk, row) in b.rows().into_iter().enumerate() {
        let (block, kb) = (kk / kc * kc, kk % kc);
        let depth = kc.min(k - block);
        let base = block * panels * width;
        for p in 0..panels {
            let c0 = p * width;
            let w = width.min(n - c0);
            let (dst, pad) = out[base + (p * depth + kb) * width..][..width].split_at_mut(w);
            match row.as_slice() {
                Some(s) => dst.copy_from_slice(&s[c0..c0 + w]),
                // A strided row (a transposed operand): slice it, as skipping into its iterator walks from the start.
                None => dst.iter_mut().zip(row.slice(s![c0..c0 + w])).for_each(|(d, &s)| *d = s),
            }
            pad.fill(0.0);
        }
    }
}

/// A float buffer whose start is 64-byte aligned, so that each 16-float row of a packed panel
/// is one cache line: a 64-byte load from a merely 16-byte aligned `Vec` splits two lines.
/// Measured on the row product (128 x 128 x 128, one thread, best of many): AVX-512 158 ->
/// 172 GFLOP/s, AVX2 93 -> 96.
#[derive(Default)]
pub(super) struct Aligned {
    buf: Vec<f32>,
    start: usize,
    len: usize,
}

impl Aligned {
    /// `len` floats, reusing the allocation (the contents are whatever they were: zeros where
    /// it grew, old values elsewhere).
    pub fn resize(&mut self, len: usize) -> &mut [f32] {
        /// Floats in 64 bytes: the most an aligned start can be past the allocation's.
        const SLACK: usize = 16;
        if self.buf.len() < len + SLACK {
            self.buf.resize(len + SLACK, 0.0);
        }
        self.start = self.buf.as_ptr().align_offset(64).min(SLACK);
        self.len = len;
        &mut self.buf[self.start..self.start + len]
    }

    /// The floats [`Aligned::resize`] made.
    pub fn get(&self) -> &[f32] {
        &self.buf[self.start..self.start + self.len]
    }
}
