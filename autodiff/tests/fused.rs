//! The fused inference path against the generic tape.

use ndarray::Array2;
use nsr_autodiff::Tape;
use nsr_autodiff::fused::{CHUNK_ROWS, Dense, forward};

fn filled(shape: (usize, usize), seed: usize, scale: f32) -> Array2<f32> {
    Array2::from_shape_fn(shape, |(i, j)| (((i * 131 + j * 71 + seed * 17) % 199) as f32 / 199.0 - 0.5) * scale)
}

#[test]
fn fused_mlp_matches_tape() {
    // Row count spans several chunks plus a ragged tail; widths as the points network.
    let m = 2 * CHUNK_ROWS + 37;
    let widths = [27, 128, 128, 128, 1];
    let x = filled((m, widths[0]), 0, 2.0);
    let ws: Vec<_> = widths.windows(2).enumerate().map(|(l, w)| filled((w[0], w[1]), l + 1, 0.5)).collect();
    let bs: Vec<_> = widths[1..].iter().enumerate().map(|(l, &w)| filled((1, w), l + 9, 0.2)).collect();
    let layers: Vec<Dense> = ws
        .iter()
        .zip(&bs)
        .enumerate()
        .map(|(l, (w, b))| Dense { weight: w.view(), bias: b.as_slice().unwrap(), relu: l + 2 < widths.len() })
        .collect();
    let mut out = Array2::<f32>::zeros((m, 1));
    forward(x.view(), &layers, out.view_mut());

    let tape = Tape::new();
    let mut h = tape.constant(x.clone());
    tape.no_grad(|| {
        for (l, (w, b)) in ws.iter().zip(&bs).enumerate() {
            h = h.matmul(&tape.constant(w.clone())).add(&tape.constant(b.clone()));
            if l + 2 < widths.len() {
                h = h.relu();
            }
        }
    });
    // Both paths sum the same products in different orders; relative to the output scale the
    // f32 difference is a few units of 1e-7 per layer, far inside issue 3's 1e-5.
    let scale = h.value().iter().fold(0.0f32, |s, v| s.max(v.abs()));
    let err = out.iter().zip(h.value().iter()).fold(0.0f32, |e, (a, b)| e.max((a - b).abs()));
    assert!(err <= 1e-5 * scale, "fused vs tape: {err} (scale {scale})");
}
