//! A fused inference path for stacks of dense layers (the MLPs of the toolkit), no tape.
//!
//! The generic tape evaluates a layer over the whole batch before the next, so at rendering
//! batch sizes (131072 points x 128 features = 64 MiB per activation) every layer streams its
//! input and output through main memory and faults in fresh pages. Here each worker thread
//! runs a chunk of rows through *all* layers in two ping-pong buffers that stay in its L2 and
//! are reused between calls, so the cost is the GEMMs' arithmetic. The weights are packed
//! once ([`DenseStack::new`]) for the GEMM kernel's row product ([`Kernel::rows_packed`]),
//! which folds bias and ReLU into its epilogue; a narrow layer (a 1-wide output) is a dot product
//! per row and output ([`Kernel::rows_dot`]), not a row tile that would use one lane in 16. Tested against the generic tape on every
//! kernel (`tests/fused.rs`, `tests/fused_train_portable.rs`).

use crate::gemm::{self, Epilogue, Kernel, Packed};
use crate::par::{SendPtr, for_ranges};
use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use std::cell::RefCell;

/// Rows per chunk: two 256 x 128 f32 buffers (256 KiB) stay in L2 beside the packed weights,
/// and the row kernels' 6-row register tile divides all but 4 of them.
pub const CHUNK_ROWS: usize = 256;

/// One dense layer `y = act(x W + b)`.
#[derive(Clone, Copy)]
pub struct Dense<'a> {
    /// `in x out` weight.
    pub weight: ArrayView2<'a, f32>,
    /// `out` bias.
    pub bias: &'a [f32],
    /// ReLU after the bias (else identity).
    pub relu: bool,
}

/// A layer's weight as [`DenseStack`] holds it.
enum Weight {
    /// Packed for the row product.
    Packed(Packed),
    /// `W^T` of a narrow layer (at most [`gemm::NARROW`] outputs: dot products).
    Transposed(Array2<f32>),
}

/// A layer as [`DenseStack`] holds it.
struct Layer {
    weight: Weight,
    bias: Vec<f32>,
    relu: bool,
    ins: usize,
    outs: usize,
}

/// A stack of dense layers prepared for [`DenseStack::forward`]: weights packed once, so
/// callers that evaluate a network many times on small batches (a sphere tracer's bands) do
/// not repack them per call.
pub struct DenseStack {
    kernel: Kernel,
    layers: Vec<Layer>,
}

thread_local! {
    static BUFFERS: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

impl DenseStack {
    /// Packs `layers` for the process's GEMM kernel ([`gemm::kernel`]).
    ///
    /// # Panics
    /// If `layers` is empty, the shapes do not chain, or a bias length differs from its layer's width.
    pub fn new(layers: &[Dense<'_>]) -> DenseStack {
        DenseStack::with_kernel(gemm::kernel(), layers)
    }

    /// Packs `layers` for `kernel` (to compare kernels in one process).
    ///
    /// # Panics
    /// As [`DenseStack::new`], and if the CPU cannot run `kernel`.
    pub fn with_kernel(kernel: Kernel, layers: &[Dense<'_>]) -> DenseStack {
        assert!(!layers.is_empty(), "no layers");
        assert!(kernel.available(), "the {kernel} kernel needs an instruction set this CPU lacks");
        let mut width = layers[0].weight.nrows();
        let layers = layers
            .iter()
            .map(|l| {
                assert_eq!(l.weight.nrows(), width, "layer input width");
                assert_eq!(l.bias.len(), l.weight.ncols(), "bias length");
                let (ins, outs) = l.weight.dim();
                width = outs;
                let weight = if outs <= gemm::NARROW {
                    Weight::Transposed(l.weight.t().as_standard_layout().into_owned())
                } else {
                    Weight::Packed(kernel.pack(l.weight))
                };
                Layer { weight, bias: l.bias.to_vec(), relu: l.relu, ins, outs }
            })
            .collect();
        DenseStack { kernel, layers }
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers[0].ins
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outs
    }

    /// Runs `x` (`m x in`) through the layers into `out` (`m x out`, row-major), split over
    /// the cores by row chunks, denormals flushed.
    ///
    /// # Panics
    /// If `x` or `out` have the wrong width, the row counts differ, or `out` is not row-major.
    pub fn forward(&self, x: ArrayView2<'_, f32>, mut out: ArrayViewMut2<'_, f32>) {
        let m = x.nrows();
        assert_eq!(x.ncols(), self.inputs(), "input width");
        assert_eq!(out.dim(), (m, self.outputs()), "output shape");
        assert!(out.is_standard_layout(), "output must be row-major");
        // The row kernel reads rows as contiguous floats.
        let x = x.as_standard_layout();
        let widest = self.layers.iter().map(|l| l.outs).max().unwrap_or(0);
        let n_out = self.outputs();
        let dst = SendPtr(out.as_mut_ptr());
        for_ranges(m.div_ceil(CHUNK_ROWS), 1, |range| {
            BUFFERS.with(|b| {
                let (ping, pong) = &mut *b.borrow_mut();
                ping.resize(CHUNK_ROWS * widest, 0.0);
                pong.resize(CHUNK_ROWS * widest, 0.0);
                for c in range {
                    let r0 = c * CHUNK_ROWS;
                    let rows = CHUNK_ROWS.min(m - r0);
                    let mut input = x.slice(ndarray::s![r0..r0 + rows, ..]);
                    let (mut cur, mut other): (&mut Vec<f32>, &mut Vec<f32>) = (ping, pong);
                    for (li, l) in self.layers.iter().enumerate() {
                        if li + 1 == self.layers.len() {
                            // SAFETY: rows r0..r0+rows of the row-major output belong to this chunk only.
                            let o = unsafe { ArrayViewMut2::from_shape_ptr((rows, n_out), dst.get().add(r0 * n_out)) };
                            self.layer(input, l, o);
                        } else {
                            let o = ArrayViewMut2::from_shape((rows, l.outs), &mut cur[..rows * l.outs])
                                .expect("buffer size");
                            self.layer(input, l, o);
                            std::mem::swap(&mut cur, &mut other);
                            input =
                                ArrayView2::from_shape((rows, l.outs), &other[..rows * l.outs]).expect("buffer size");
                        }
                    }
                }
            });
        });
    }

    fn layer(&self, x: ArrayView2<'_, f32>, l: &Layer, out: ArrayViewMut2<'_, f32>) {
        let epi = Epilogue { bias: Some(&l.bias), relu: l.relu, ..Epilogue::default() };
        match &l.weight {
            Weight::Packed(w) => self.kernel.rows_packed(x, w, out, epi),
            Weight::Transposed(wt) => self.kernel.rows_dot(x, wt.view(), out, epi),
        }
    }
}

/// Runs `x` (`m x in`) through `layers` into `out` (`m x out`, row-major): [`DenseStack::new`]
/// then [`DenseStack::forward`], for callers that evaluate a network once.
///
/// # Panics
/// If the layer shapes do not chain, or `out` has the wrong shape or is not row-major.
pub fn forward(x: ArrayView2<'_, f32>, layers: &[Dense<'_>], out: ArrayViewMut2<'_, f32>) {
    DenseStack::new(layers).forward(x, out)
}
