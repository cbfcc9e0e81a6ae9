//! A trained distance network as an [`Sdf`], so the sphere tracer and marching cubes take it like any analytic
//! field. Evaluation runs without a tape, in the batches the caller hands over: ReLU networks take the fused
//! paths of [`nsr_autodiff::fused`] (distances by a [`DenseStack`] packed once, gradients by
//! [`fused::gradients`] pulled back through the encoding), other activations the tape in bounded chunks.

use super::{Activation, Mlp, NetworkConfig, SdfNetwork, forward_var};
use nsr_autodiff::fused::{self, Dense, DenseStack, ReluMlp};
use nsr_autodiff::ndarray::{Array2, ArrayView2, ArrayViewMut2};
use nsr_autodiff::{Tape, grad};
use nsr_render::accel::{GridSettings, OccupancyGrid, SkippingSdf};
use nsr_sdf::{Aabb, Points, Sdf, Vec3};
use std::cell::RefCell;

/// Points per evaluation chunk on the tape paths (bounds the tape's memory, ~130 KiB per layer of 128).
const TAPE_CHUNK: usize = 4096;

/// Points at which [`NeuralSdf::skipping`] measures gradient norms for its Lipschitz estimate: a 16^3 lattice,
/// offset from the grid's cell centres (whose secants the grid measures itself).
const SLOPE_SAMPLES_PER_AXIS: usize = 16;

/// Points per fused gradient call: chunks bound the encoded features' memory (27 floats per point) while staying
/// large enough to keep both cores busy.
const GRADIENT_CHUNK: usize = 4096;

thread_local! {
    /// Per-thread input buffers of the fused distance path (points, then their encoding), reused between calls so
    /// the tracer's once-per-iteration batches do not touch the allocator.
    static INPUTS: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// A frozen copy of a network's weights that answers distance queries (thread-safe, unlike the trainer's
/// parameter set).
pub struct NeuralSdf {
    config: NetworkConfig,
    mlp: Mlp,
    weights: Vec<Array2<f32>>,
    bounds: Aabb,
    /// The weights packed for the fused inference path (plain ReLU stacks only), so the tracer's many small
    /// batches do not repack them.
    stack: Option<DenseStack>,
}

impl NeuralSdf {
    /// Freezes `net`. `bounds` is where its surface of interest lies (the tracer and marching cubes look only
    /// there): a network is not an exact distance, and outside its training region its zero set means nothing.
    pub fn new(net: &SdfNetwork, bounds: Aabb) -> Self {
        let (config, mlp) = (net.config.clone(), net.mlp.clone());
        let weights: Vec<Array2<f32>> = net.params.iter().map(|p| p.value().clone()).collect();
        let k = config.point_encoding().params();
        let stack = (config.activation == Activation::Relu && config.skips.is_empty()).then(|| {
            let relu = mlp.relu_mlp(&weights[k..]);
            let last = relu.layers.len() - 1;
            let layers: Vec<Dense<'_>> = relu
                .layers
                .iter()
                .enumerate()
                .map(|(l, &(weight, bias))| Dense { weight, bias, relu: l < last })
                .collect();
            DenseStack::new(&layers)
        });
        Self { config, mlp, weights, bounds, stack }
    }

    /// The network's shape.
    pub fn config(&self) -> &NetworkConfig {
        &self.config
    }

    /// The weights in order (a hash grid's table first, then `w0, b0, w1, b1, ...`; `in x out` weights, `1 x out`
    /// biases).
    pub fn weights(&self) -> &[Array2<f32>] {
        &self.weights
    }

    /// Whether the fused gradient path applies: ReLU on the harmonic encoding alone (the fused inference path also
    /// needs no skips).
    fn is_relu(&self) -> bool {
        self.config.activation == Activation::Relu && self.config.hash_grid.is_none()
    }

    fn points_array(points: Points<'_>, range: std::ops::Range<usize>) -> Array2<f32> {
        Array2::from_shape_fn((range.len(), 3), |(i, j)| {
            let k = range.start + i;
            [points.x[k], points.y[k], points.z[k]][j]
        })
    }

    fn relu_mlp(&self) -> ReluMlp<'_> {
        self.mlp.relu_mlp(&self.weights[self.config.point_encoding().params()..])
    }

    /// Distances of a plain ReLU stack through the fused inference path, inputs in this thread's buffers.
    fn distances_fused(&self, stack: &DenseStack, points: Points<'_>, out: &mut [f32]) {
        let n = points.len();
        if self.config.hash_grid.is_some() {
            let e = self.config.point_encoding().encode(&self.weights, Self::points_array(points, 0..n).view());
            stack.forward(e.view(), ArrayViewMut2::from_shape((n, 1), out).expect("one distance per row"));
            return;
        }
        let h = self.config.encoding();
        // Taken out of the thread-local for the call: the forward pass forks, and while it waits this thread may
        // run another tracer band that lands here again (which then starts from fresh buffers).
        let (mut xyz, mut features) = INPUTS.with(|b| b.take());
        xyz.resize(3 * n, 0.0);
        features.resize(n * h.width(), 0.0);
        for (i, p) in xyz.chunks_exact_mut(3).enumerate() {
            p.copy_from_slice(&[points.x[i], points.y[i], points.z[i]]);
        }
        let x = ArrayView2::from_shape((n, 3), &xyz[..3 * n]).expect("3 per point");
        let mut e = ArrayViewMut2::from_shape((n, h.width()), &mut features[..n * h.width()]).expect("width");
        h.encode_into(x, e.view_mut());
        let out = ArrayViewMut2::from_shape((n, 1), out).expect("one distance per row");
        stack.forward(e.view(), out);
        INPUTS.with(|b| b.replace((xyz, features)));
    }

    fn distances_tape(&self, x: Array2<f32>, out: &mut [f32]) {
        let tape = Tape::<f32>::new();
        tape.no_grad(|| {
            let w: Vec<_> = self.weights.iter().map(|a| tape.constant(a.clone())).collect();
            let d = forward_var(&self.config, &w, &tape.constant(x));
            out.copy_from_slice(d.value().as_slice().expect("fresh arrays are standard layout"));
        });
    }

    /// Gradients of the distance (`N x 3`) at `x` (`N x 3`): fused for ReLU networks, on the tape otherwise.
    pub fn gradients(&self, x: Array2<f32>) -> Array2<f32> {
        if !self.is_relu() {
            return self.gradients_tape(x);
        }
        let h = self.config.encoding();
        let mlp = self.relu_mlp();
        let mut out = Array2::zeros((x.nrows(), 3));
        for start in (0..x.nrows()).step_by(GRADIENT_CHUNK) {
            let end = (start + GRADIENT_CHUNK).min(x.nrows());
            let xs = x.slice(nsr_autodiff::ndarray::s![start..end, ..]);
            let e = h.encode(xs);
            let (_, grad) = fused::gradients(&mlp, e.view());
            let g = h.pullback_encoded(e.view(), grad.view());
            out.slice_mut(nsr_autodiff::ndarray::s![start..end, ..]).assign(&g);
        }
        out
    }

    /// The largest gradient norm at a lattice of points over the bounds (a lower estimate of the Lipschitz
    /// constant there).
    pub fn sampled_slope(&self) -> f32 {
        let (lo, hi) = (self.bounds.min, self.bounds.max);
        let n = SLOPE_SAMPLES_PER_AXIS;
        // A quarter-spacing offset keeps the lattice off the box's symmetry planes and the grid's cell centres.
        let x = Array2::from_shape_fn((n * n * n, 3), |(i, a)| {
            let k = [i % n, i / n % n, i / (n * n)][a];
            lo[a] + (hi[a] - lo[a]) * (k as f32 + 0.25) / n as f32
        });
        let g = self.gradients(x);
        g.outer_iter().map(|r| r.dot(&r).sqrt()).filter(|v| v.is_finite()).fold(0.0, f32::max)
    }

    /// This field behind an occupancy grid over its bounds, for fast tracing (see [`SkippingSdf`]); the grid's
    /// Lipschitz estimate includes [`NeuralSdf::sampled_slope`].
    pub fn skipping(&self, settings: GridSettings) -> SkippingSdf<&Self> {
        let grid = OccupancyGrid::build(self, self.bounds, settings, self.sampled_slope());
        SkippingSdf::new(self, grid)
    }

    /// [`NeuralSdf::gradients`] on the tape, in chunks (any activation).
    fn gradients_tape(&self, x: Array2<f32>) -> Array2<f32> {
        let mut out = Array2::zeros((x.nrows(), 3));
        for start in (0..x.nrows()).step_by(TAPE_CHUNK) {
            let end = (start + TAPE_CHUNK).min(x.nrows());
            let tape = Tape::<f32>::new();
            let w: Vec<_> = self.weights.iter().map(|a| tape.constant(a.clone())).collect();
            let xv = tape.var(x.slice(nsr_autodiff::ndarray::s![start..end, ..]).to_owned());
            let d = forward_var(&self.config, &w, &xv);
            let [g] = grad(&[&d.sum()], &[&xv], false).expect("x is on the tape").try_into().expect("one input");
            out.slice_mut(nsr_autodiff::ndarray::s![start..end, ..]).assign(g.value());
        }
        out
    }
}

impl Sdf for NeuralSdf {
    fn distance(&self, p: Vec3) -> f32 {
        let mut out = [0.0];
        self.distance_batch(Points::new(&[p.x], &[p.y], &[p.z]), &mut out);
        out[0]
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        if p.iter().any(|v| v.is_nan()) {
            return Vec3::repeat(f32::NAN);
        }
        let g = self.gradients(Array2::from_shape_vec((1, 3), vec![p.x, p.y, p.z]).expect("1 x 3"));
        Vec3::new(g[[0, 0]], g[[0, 1]], g[[0, 2]])
    }

    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn distance_batch(&self, points: Points<'_>, out: &mut [f32]) {
        assert_eq!(points.len(), out.len(), "distance_batch: output length differs from the batch");
        if let Some(stack) = &self.stack {
            self.distances_fused(stack, points, out);
        } else {
            for start in (0..points.len()).step_by(TAPE_CHUNK) {
                let end = (start + TAPE_CHUNK).min(points.len());
                self.distances_tape(Self::points_array(points, start..end), &mut out[start..end]);
            }
        }
        // ReLU maps NaN to 0 (as the kernels' max does), so a NaN point would get a plausible distance.
        for (i, o) in out.iter_mut().enumerate() {
            if points.get(i).iter().any(|v| v.is_nan()) {
                *o = f32::NAN;
            }
        }
    }

    fn normal_batch(&self, points: Points<'_>, out: &mut [Vec3]) {
        assert_eq!(points.len(), out.len(), "normal_batch: output length differs from the batch");
        let g = self.gradients(Self::points_array(points, 0..points.len()));
        for (o, r) in out.iter_mut().zip(g.outer_iter()) {
            let v = Vec3::new(r[0], r[1], r[2]);
            let n = v.norm();
            *o = if n > 0.0 && n.is_finite() { v / n } else { Vec3::zeros() };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Init;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    fn field(skips: Vec<usize>, activation: Activation) -> NeuralSdf {
        let cfg =
            NetworkConfig { harmonic_freqs: 3, hidden_layers: 3, hidden_width: 32, skips, activation, hash_grid: None };
        let net = SdfNetwork::new(cfg, Init::Geometric { radius: 0.5 }, &mut Pcg64::seed_from_u64(5)).unwrap();
        NeuralSdf::new(&net, Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0)))
    }

    fn points(n: usize) -> Array2<f32> {
        let mut rng = Pcg64::seed_from_u64(9);
        Array2::from_shape_simple_fn((n, 3), || rng.random_range(-1.0f32..1.0))
    }

    #[test]
    fn fused_gradients_match_the_tape() {
        // Both paths compute the same sums in f32 in different orders: gradients of size ~1 through 4 layers of 32
        // agree to a few hundred ulps, well inside 1e-4.
        for skips in [vec![], vec![2]] {
            let f = field(skips, Activation::Relu);
            let x = points(GRADIENT_CHUNK + 37);
            let (fast, tape) = (f.gradients(x.clone()), f.gradients_tape(x));
            for (a, b) in fast.iter().zip(tape.iter()) {
                assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "fused {a} vs tape {b}");
            }
        }
    }

    #[test]
    fn fused_distances_match_the_tape_and_reuse_buffers() {
        let f = field(vec![], Activation::Relu);
        for n in [700, 3, 2500] {
            let x = points(n);
            let col = |j: usize| x.column(j).to_vec();
            let (xs, ys, zs) = (col(0), col(1), col(2));
            let mut fast = vec![0.0; n];
            f.distance_batch(Points::new(&xs, &ys, &zs), &mut fast);
            let mut tape = vec![0.0; n];
            f.distances_tape(x.clone(), &mut tape);
            // Same argument as the gradient test: summation order only.
            for (a, b) in fast.iter().zip(&tape) {
                assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "fused {a} vs tape {b}");
            }
        }
    }

    #[test]
    fn softplus_normals_are_unit_tape_gradients() {
        let f = field(vec![], Activation::Softplus { beta: 100.0 });
        let x = points(5);
        let g = f.gradients(x.clone());
        let col = |j: usize| x.column(j).to_vec();
        let mut n = vec![Vec3::zeros(); 5];
        f.normal_batch(Points::new(&col(0), &col(1), &col(2)), &mut n);
        for (r, n) in g.outer_iter().zip(&n) {
            let v = Vec3::new(r[0], r[1], r[2]);
            assert!((n - v / v.norm()).norm() <= 1e-6);
        }
    }
}
