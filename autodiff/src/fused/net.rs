//! The network the fused training step runs, and the widths derived from it once per call.

use crate::gemm;
use ndarray::ArrayView2;

/// A ReLU MLP `E -> y`: layers `l = 0..n`, layer `l` computes `z = x_l W_l + b_l`, hidden
/// layers apply ReLU, the last is linear (1 output for the training step, [`super::step`]; any
/// width for the op's passes, [`super::values`] and [`super::vjp()`]). `x_0 = E` (features,
/// `N x F`). For `l` in `skips` (`l >= 1`), the layer input is the concatenation `[h_{l-1}, E]`
/// along columns (hidden first, then the features), the course's `MLPWithInputSkips` convention.
pub struct ReluMlp<'a> {
    /// `(W_l, b_l)` per layer: `in x out` weight and `out` bias.
    pub layers: Vec<(ArrayView2<'a, f32>, &'a [f32])>,
    /// Layers whose input also takes the features.
    pub skips: &'a [usize],
}

/// Widths of every layer, checked against the weights.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Plan {
    /// Feature count F.
    pub features: usize,
    /// Output width of each layer.
    pub outs: Vec<usize>,
    /// Input width of each layer (`outs[l-1]`, plus F at skip layers).
    pub ins: Vec<usize>,
    /// Whether each layer takes the features as extra input.
    pub skip: Vec<bool>,
}

impl Plan {
    /// The widths of `mlp` on `features` inputs.
    ///
    /// # Panics
    /// If the layers do not chain or a skip index is 0 or past the last layer.
    pub fn new(mlp: &ReluMlp<'_>, features: usize) -> Plan {
        let n = mlp.layers.len();
        assert!(n > 0, "no layers");
        assert!(features > 0, "no features");
        let mut skip = vec![false; n];
        for &s in mlp.skips {
            assert!(s >= 1 && s < n, "skip layer {s} outside 1..{n}");
            skip[s] = true;
        }
        let (mut ins, mut outs) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for (l, (w, b)) in mlp.layers.iter().enumerate() {
            let want = if l == 0 { features } else { outs[l - 1] + if skip[l] { features } else { 0 } };
            assert_eq!(w.nrows(), want, "layer {l}: weight rows");
            assert!(w.ncols() > 0, "layer {l}: no outputs");
            assert_eq!(b.len(), w.ncols(), "layer {l}: bias length");
            ins.push(want);
            outs.push(w.ncols());
        }
        Plan { features, outs, ins, skip }
    }

    /// Number of layers.
    pub fn layers(&self) -> usize {
        self.outs.len()
    }

    /// Output width of the network.
    pub fn outputs(&self) -> usize {
        self.outs[self.layers() - 1]
    }

    /// Whether the last layer is narrow ([`gemm::NARROW`] outputs or fewer): its forward is dot
    /// products, and its weight gradient is kept transposed (`out x in`; for 1 output the same
    /// floats as `in x out`).
    pub fn transposed_top(&self) -> bool {
        self.outputs() <= gemm::NARROW
    }

    /// Row stride of hidden layer `l`'s saved output: its width, plus room for the features
    /// when the next layer is a skip, so that buffer *is* the next layer's input.
    pub fn stride(&self, l: usize) -> usize {
        self.ins[l + 1]
    }

    /// Widest layer input or output (scratch row width).
    pub fn widest(&self) -> usize {
        self.ins.iter().chain(&self.outs).copied().max().unwrap_or(0)
    }
}
