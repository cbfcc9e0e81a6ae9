//! Shared by `fused.rs` (every kernel) and `fused_train_portable.rs` (`NSR_GEMM=portable`):
//! [`nsr_autodiff::fused::forward`] and [`DenseStack`] on a chosen kernel against the tape.

use ndarray::{Array2, ArrayView2};
use nsr_autodiff::Tape;
use nsr_autodiff::fused::{CHUNK_ROWS, Dense, DenseStack, forward};
use nsr_autodiff::gemm::{self, Kernel};

fn filled(shape: (usize, usize), seed: usize, scale: f32) -> Array2<f32> {
    Array2::from_shape_fn(shape, |(i, j)| (((i * 131 + j * 71 + seed * 17) % 199) as f32 / 199.0 - 0.5) * scale)
}

/// The same layers on the tape: matmul, bias, ReLU.
fn tape_forward(x: ArrayView2<'_, f32>, ws: &[Array2<f32>], bs: &[Array2<f32>], relu: &[bool]) -> Array2<f32> {
    let tape = Tape::new();
    let mut h = tape.constant(x.to_owned());
    tape.no_grad(|| {
        for ((w, b), &r) in ws.iter().zip(bs).zip(relu) {
            h = h.matmul(&tape.constant(w.clone())).add(&tape.constant(b.clone()));
            if r {
                h = h.relu();
            }
        }
    });
    h.value().to_owned()
}

/// Both paths sum the same products in different orders; relative to the output scale the
/// f32 difference is a few units of 1e-7 per layer, far inside issue 3's 1e-5.
fn assert_close(got: &Array2<f32>, want: &Array2<f32>, what: &str) {
    assert_eq!(got.dim(), want.dim(), "{what}: shape");
    let scale = want.iter().fold(0.0f32, |s, v| s.max(v.abs()));
    let err = got.iter().zip(want).fold(0.0f32, |e, (a, b)| e.max((a - b).abs()));
    assert!(err <= 1e-5 * scale, "{what}: fused vs tape {err} (scale {scale})");
}

/// Networks as the toolkit's (27 -> 128 ... -> 1), one with a 1-wide hidden layer and a ReLU
/// output, one with a wide output; rows span several chunks plus a ragged tail; one input is
/// a transposed view (not row-major); one [`DenseStack`] serves two batches. The fused path
/// runs on `kernel` (and [`forward`], which takes the process's kernel, when that is it).
pub fn forward_matches_tape(kernel: Kernel) {
    let nets: [(&[usize], &[bool]); 3] = [
        (&[27, 128, 128, 128, 1], &[true, true, true, false]),
        (&[5, 40, 1, 33, 1], &[true, false, true, true]),
        (&[9, 64, 70], &[true, false]),
    ];
    for (widths, relu) in nets {
        let ws: Vec<_> = widths.windows(2).enumerate().map(|(l, w)| filled((w[0], w[1]), l + 1, 0.5)).collect();
        let bs: Vec<_> = widths[1..].iter().enumerate().map(|(l, &w)| filled((1, w), l + 9, 0.2)).collect();
        let layers: Vec<Dense> = ws
            .iter()
            .zip(&bs)
            .zip(relu)
            .map(|((w, b), &relu)| Dense { weight: w.view(), bias: b.as_slice().unwrap(), relu })
            .collect();
        let out_w = widths[widths.len() - 1];
        let m = 2 * CHUNK_ROWS + 37;
        let x = filled((m, widths[0]), 0, 2.0);
        let mut out = Array2::<f32>::zeros((m, out_w));
        let stack = DenseStack::with_kernel(kernel, &layers);
        if kernel == gemm::kernel() {
            forward(x.view(), &layers, out.view_mut());
        } else {
            stack.forward(x.view(), out.view_mut());
        }
        assert_close(&out, &tape_forward(x.view(), &ws, &bs, relu), &format!("{kernel}: {widths:?}, {m} rows"));

        let xt = filled((widths[0], 7), 3, 2.0);
        let mut small = Array2::<f32>::zeros((7, out_w));
        stack.forward(xt.t(), small.view_mut());
        assert_close(&small, &tape_forward(xt.t(), &ws, &bs, relu), &format!("{kernel}: {widths:?}, transposed input"));
        stack.forward(x.view(), out.view_mut());
        assert_close(&out, &tape_forward(x.view(), &ws, &bs, relu), &format!("{kernel}: {widths:?}, reused stack"));
    }
}
