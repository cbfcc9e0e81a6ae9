//! A fused inference path for stacks of dense layers (the MLPs of the toolkit), no tape.
//!
//! The generic tape evaluates a layer over the whole batch before the next, so at rendering
//! batch sizes (131072 points x 128 features = 64 MiB per activation) every layer streams its
//! input and output through main memory and faults in fresh pages. Here each worker thread
//! runs a chunk of rows through *all* layers in two ping-pong buffers that stay in its L2 and
//! are reused between calls, so the cost is the GEMMs' arithmetic. Tested against the generic
//! tape (`tests/fused.rs`).

use crate::par::{SendPtr, for_ranges};
use ndarray::{ArrayView2, ArrayViewMut2};
use std::cell::RefCell;

/// Rows per chunk: two 1024 x 128 f32 buffers (1 MiB) fit the 2 MiB L2 beside the packed
/// weights, and the per-chunk packing of a 128 x 128 weight is ~2% of that chunk's GEMM.
pub const CHUNK_ROWS: usize = 1024;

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

thread_local! {
    static BUFFERS: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// Runs `x` (`m x in`) through `layers` into `out` (`m x out`, row-major), split over the
/// cores by row chunks, denormals flushed.
///
/// # Panics
/// If the layer shapes do not chain, or `out` has the wrong shape or is not row-major.
pub fn forward(x: ArrayView2<'_, f32>, layers: &[Dense<'_>], mut out: ArrayViewMut2<'_, f32>) {
    assert!(!layers.is_empty(), "no layers");
    let m = x.nrows();
    let mut width = x.ncols();
    for l in layers {
        assert_eq!(l.weight.nrows(), width, "layer input width");
        assert_eq!(l.bias.len(), l.weight.ncols(), "bias length");
        width = l.weight.ncols();
    }
    assert_eq!(out.dim(), (m, width), "output shape");
    assert!(out.is_standard_layout(), "output must be row-major");
    let widest = layers.iter().map(|l| l.weight.ncols()).max().unwrap_or(0);
    let n_out = width;
    let dst = SendPtr(out.as_mut_ptr());
    let chunks = m.div_ceil(CHUNK_ROWS);
    for_ranges(chunks, 1, |range| {
        BUFFERS.with(|b| {
            let (ping, pong) = &mut *b.borrow_mut();
            ping.resize(CHUNK_ROWS * widest, 0.0);
            pong.resize(CHUNK_ROWS * widest, 0.0);
            for c in range {
                let r0 = c * CHUNK_ROWS;
                let rows = CHUNK_ROWS.min(m - r0);
                let mut input = x.slice(ndarray::s![r0..r0 + rows, ..]);
                let mut cur: &mut Vec<f32> = ping;
                let mut other: &mut Vec<f32> = pong;
                for (li, l) in layers.iter().enumerate() {
                    let w = l.weight.ncols();
                    if li + 1 == layers.len() {
                        // SAFETY: rows r0..r0+rows of the row-major output belong to this chunk only.
                        let o = unsafe { ArrayViewMut2::from_shape_ptr((rows, n_out), dst.get().add(r0 * n_out)) };
                        layer(input, l, o);
                    } else {
                        let o = ArrayViewMut2::from_shape((rows, w), &mut cur[..rows * w]).expect("buffer size");
                        layer(input, l, o);
                        std::mem::swap(&mut cur, &mut other);
                        input = ArrayView2::from_shape((rows, w), &other[..rows * w]).expect("buffer size");
                    }
                }
            }
        });
    });
}

fn layer(x: ArrayView2<'_, f32>, l: &Dense<'_>, out: ArrayViewMut2<'_, f32>) {
    match crate::gemm::kernel() {
        #[cfg(target_arch = "x86_64")]
        crate::gemm::Kernel::Avx512 => crate::gemm::avx512::sgemm_ex(
            1.0,
            x,
            l.weight,
            0.0,
            out,
            crate::gemm::avx512::Epilogue { bias: Some(l.bias), relu: l.relu },
            false,
        ),
        _ => crate::gemm::gemm_bias_act_portable(x, l.weight, l.bias, l.relu, out),
    }
}
