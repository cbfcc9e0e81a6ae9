//! What a product does to each finished element before storing it, shared by every kernel.

use ndarray::{ArrayView2, ArrayViewMut2, Zip};

/// `C = mask(relu(P + [C] + bias))` for a product `P`, in this order: the SIMD kernels apply it
/// to each register tile before the one store (so a linear layer, or a backward pass through a
/// ReLU, costs one pass over its output); the portable kernel applies it in a pass after the
/// GEMM. `Epilogue::default()` is a plain overwrite, `C = P`.
#[derive(Clone, Copy, Default, Debug)]
pub struct Epilogue<'a> {
    /// Add the existing C (`C += P`); otherwise C is only written (it may be uninitialised).
    pub accumulate: bool,
    /// A row added to every row (length n).
    pub bias: Option<&'a [f32]>,
    /// `max(., 0)` after the bias (NaN becomes 0, as `maxps` does).
    pub relu: bool,
    /// Zero where this `m x n` array is not `> 0` (a saved ReLU output: the ReLU's derivative;
    /// NaN counts as not), last.
    pub mask: Option<ArrayView2<'a, f32>>,
}

impl Epilogue<'_> {
    /// `C += P` and nothing else.
    pub const ACCUMULATE: Epilogue<'static> = Epilogue { accumulate: true, bias: None, relu: false, mask: None };

    /// Panics unless the bias and mask fit an `m x n` output.
    pub(super) fn check(&self, m: usize, n: usize) {
        if let Some(bias) = self.bias {
            assert_eq!(bias.len(), n, "bias length");
        }
        if let Some(h) = &self.mask {
            assert_eq!(h.dim(), (m, n), "mask shape");
        }
    }

    /// The elementwise part (bias, ReLU, mask) on a finished `C`, one pass.
    pub(super) fn pointwise(&self, c: ArrayViewMut2<'_, f32>) {
        if self.bias.is_none() && !self.relu && self.mask.is_none() {
            return;
        }
        let _g = crate::ftz::FtzGuard::new();
        let (bias, relu) = (self.bias, self.relu);
        let apply = |(_, j): (usize, usize), x: f32| {
            let x = match bias {
                Some(b) => x + b[j],
                None => x,
            };
            if !relu || x > 0.0 { x } else { 0.0 }
        };
        match self.mask {
            Some(h) => Zip::indexed(c).and(h).for_each(|ij, v, &h| *v = if h > 0.0 { apply(ij, *v) } else { 0.0 }),
            None => Zip::indexed(c).for_each(|ij, v| *v = apply(ij, *v)),
        }
    }

    /// `C = epi(P)` with the product `P` already computed (rare layouts and degenerate shapes
    /// of the SIMD kernels).
    pub(super) fn fold(&self, mut c: ArrayViewMut2<'_, f32>, p: ArrayView2<'_, f32>) {
        let accumulate = self.accumulate;
        Zip::from(c.view_mut()).and(p).for_each(|c, &p| *c = if accumulate { *c + p } else { p });
        self.pointwise(c);
    }
}
