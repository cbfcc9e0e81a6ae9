//! A trained distance network as an [`Sdf`], so the sphere tracer and marching cubes take it like any analytic
//! field. Evaluation runs without a tape, in the batches the caller hands over.

use super::{Activation, NetworkConfig, SdfNetwork, forward_var};
use nsr_autodiff::fused::{self, Dense};
use nsr_autodiff::ndarray::{Array2, ArrayView2};
use nsr_autodiff::{Tape, grad};
use nsr_sdf::{Aabb, Points, Sdf, Vec3};

/// Points per evaluation chunk on the tape paths (bounds the tape's memory, ~130 KiB per layer of 128).
const TAPE_CHUNK: usize = 4096;

/// A frozen copy of a network's weights that answers distance queries (thread-safe, unlike the trainer's
/// parameter set).
pub struct NeuralSdf {
    config: NetworkConfig,
    weights: Vec<Array2<f32>>,
    bounds: Aabb,
}

impl NeuralSdf {
    /// Freezes `net`. `bounds` is where its surface of interest lies (the tracer and marching cubes look only
    /// there): a network is not an exact distance, and outside its training region its zero set means nothing.
    pub fn new(net: &SdfNetwork, bounds: Aabb) -> Self {
        Self { config: net.config.clone(), weights: net.params.iter().map(|p| p.value().clone()).collect(), bounds }
    }

    /// The network's shape.
    pub fn config(&self) -> &NetworkConfig {
        &self.config
    }

    /// Whether the plain layer stack of the fused inference path applies (ReLU, no skips).
    fn is_plain_relu(&self) -> bool {
        self.config.activation == Activation::Relu && self.config.skips.is_empty()
    }

    fn points_array(points: Points<'_>, range: std::ops::Range<usize>) -> Array2<f32> {
        Array2::from_shape_fn((range.len(), 3), |(i, j)| {
            let k = range.start + i;
            [points.x[k], points.y[k], points.z[k]][j]
        })
    }

    fn distances_fused(&self, x: ArrayView2<'_, f32>, out: &mut [f32]) {
        let e = self.config.encoding().encode(x);
        let last = self.config.hidden_layers;
        let layers: Vec<Dense<'_>> = (0..=last)
            .map(|l| Dense {
                weight: self.weights[2 * l].view(),
                bias: self.weights[2 * l + 1].as_slice().expect("biases are standard layout"),
                relu: l < last,
            })
            .collect();
        let out = nsr_autodiff::ndarray::ArrayViewMut2::from_shape((x.nrows(), 1), out).expect("one distance per row");
        fused::forward(e.view(), &layers, out);
    }

    fn distances_tape(&self, x: Array2<f32>, out: &mut [f32]) {
        let tape = Tape::<f32>::new();
        tape.no_grad(|| {
            let w: Vec<_> = self.weights.iter().map(|a| tape.constant(a.clone())).collect();
            let d = forward_var(&self.config, &w, &tape.constant(x));
            out.copy_from_slice(d.value().as_slice().expect("fresh arrays are standard layout"));
        });
    }

    /// Gradients of the distance (`N x 3`) at `x` (`N x 3`).
    pub fn gradients(&self, x: Array2<f32>) -> Array2<f32> {
        let tape = Tape::<f32>::new();
        let w: Vec<_> = self.weights.iter().map(|a| tape.constant(a.clone())).collect();
        let xv = tape.var(x);
        let d = forward_var(&self.config, &w, &xv);
        let [g] = grad(&[&d.sum()], &[&xv], false).expect("x is on the tape").try_into().expect("one input");
        g.value().clone()
    }
}

impl Sdf for NeuralSdf {
    fn distance(&self, p: Vec3) -> f32 {
        let mut out = [0.0];
        self.distance_batch(Points::new(&[p.x], &[p.y], &[p.z]), &mut out);
        out[0]
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let g = self.gradients(Array2::from_shape_vec((1, 3), vec![p.x, p.y, p.z]).expect("1 x 3"));
        Vec3::new(g[[0, 0]], g[[0, 1]], g[[0, 2]])
    }

    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn distance_batch(&self, points: Points<'_>, out: &mut [f32]) {
        assert_eq!(points.len(), out.len(), "distance_batch: output length differs from the batch");
        if self.is_plain_relu() {
            let x = Self::points_array(points, 0..points.len());
            self.distances_fused(x.view(), out);
            return;
        }
        for start in (0..points.len()).step_by(TAPE_CHUNK) {
            let end = (start + TAPE_CHUNK).min(points.len());
            self.distances_tape(Self::points_array(points, start..end), &mut out[start..end]);
        }
    }

    fn normal_batch(&self, points: Points<'_>, out: &mut [Vec3]) {
        assert_eq!(points.len(), out.len(), "normal_batch: output length differs from the batch");
        for start in (0..points.len()).step_by(TAPE_CHUNK) {
            let end = (start + TAPE_CHUNK).min(points.len());
            let g = self.gradients(Self::points_array(points, start..end));
            for (o, r) in out[start..end].iter_mut().zip(g.outer_iter()) {
                let v = Vec3::new(r[0], r[1], r[2]);
                let n = v.norm();
                *o = if n > 0.0 && n.is_finite() { v / n } else { Vec3::zeros() };
            }
        }
    }
}
