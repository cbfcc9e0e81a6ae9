//! A multilayer perceptron, defined once for every network of the toolkit: the distance network of the points
//! fit, and VolSDF's geometry and colour networks.
//!
//! Layer `l = 0 ..= hidden_layers` computes `z = x W_l + b_l` with an `in x out` weight (the transpose of PyTorch's
//! `nn.Linear.weight`, so `y = x W + b`) and a `1 x out` bias; hidden layers apply the activation, the last is
//! linear. A hidden layer `l` listed in `skips` takes `[h, input]` (hidden first), as the course's
//! `MLPWithInputSkips` does. Parameters are named `{prefix}layers.{l}.weight` and `{prefix}layers.{l}.bias`:
//! the names checkpoints store.
//!
//! The MLP holds no weights: [`Mlp::add_params`] registers them in a caller's [`ParamSet`] (one set, one
//! optimiser, however many networks a model has), and the evaluation paths take them as a slice in layer order
//! (`w0, b0, w1, b1, ...`): on a tape ([`Mlp::forward_var`], generic over the float so f64 gradient checks run
//! the same code; [`Mlp::forward_fused`], the same network as one tape op when it is ReLU) or as the fused ReLU
//! passes take them ([`Mlp::relu_mlp`]).

use crate::{Error, Result};
use nsr_autodiff::fused::ReluMlp;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{ParamSet, Real, Var, concat, relu_mlp};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Hidden-layer non-linearity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type", deny_unknown_fields)]
pub enum Activation {
    /// `max(x, 0)`: the course's choice; training and inference take the hand-fused paths.
    Relu,
    /// `log(1 + exp(beta x)) / beta`: smooth, so normals are continuous (IGR uses beta = 100).
    Softplus {
        /// Sharpness (> 0).
        beta: f32,
    },
}

/// How the weights start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type", deny_unknown_fields)]
pub enum Init {
    /// PyTorch's `nn.Linear` default, `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`; the course follows it with sphere
    /// pretraining.
    Default,
    /// Geometric initialisation (Atzmon & Lipman, SAL; Gropp et al., IGR): the network starts as the distance to a
    /// sphere of `radius`, so no pretraining is needed.
    Geometric {
        /// Radius of the initial sphere (> 0).
        radius: f32,
    },
}

/// The shape of an MLP.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Hidden layers.
    pub hidden_layers: usize,
    /// Width of every hidden layer.
    pub hidden_width: usize,
    /// Hidden layers (1 ..) whose input is the previous layer's output with the network's input appended.
    pub skips: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
}

/// Name of layer `l`'s weight under `prefix`.
pub fn weight_name(prefix: &str, l: usize) -> String {
    format!("{prefix}layers.{l}.weight")
}

/// Name of layer `l`'s bias under `prefix`.
pub fn bias_name(prefix: &str, l: usize) -> String {
    format!("{prefix}layers.{l}.bias")
}

impl Mlp {
    /// Parameters (weights and biases) in layer order.
    pub fn param_count(&self) -> usize {
        2 * (self.hidden_layers + 1)
    }

    /// `(fan_in, fan_out)` of every layer, the output layer last.
    pub fn layer_shapes(&self) -> Vec<(usize, usize)> {
        (0..=self.hidden_layers)
            .map(|l| {
                let fan_in = if l == 0 {
                    self.inputs
                } else {
                    self.hidden_width + if self.skips.contains(&l) { self.inputs } else { 0 }
                };
                (fan_in, if l == self.hidden_layers { self.outputs } else { self.hidden_width })
            })
            .collect()
    }

    /// Multiply-adds of one row's forward pass.
    pub fn forward_macs(&self) -> usize {
        self.layer_shapes().iter().map(|(i, o)| i * o).sum()
    }

    /// Registers freshly initialised weights in `params` under `prefix` and returns their positions there.
    /// `raw_inputs` are the input columns that carry the raw coordinates: geometric initialisation keeps only
    /// those live at the layers that read the input (the sin/cos of an encoding would add high-frequency noise to
    /// the initial sphere: the NeuS/VolSDF treatment of encodings).
    ///
    /// # Errors
    /// A geometric radius that is not a finite number > 0 (named as `training.init.radius`), or a name already in
    /// `params`.
    pub fn add_params<R: Rng + ?Sized>(
        &self,
        prefix: &str,
        init: Init,
        raw_inputs: Range<usize>,
        params: &mut ParamSet<f32>,
        rng: &mut R,
    ) -> Result<Range<usize>> {
        if let Init::Geometric { radius } = init
            && !(radius.is_finite() && radius > 0.0)
        {
            return Err(Error::Config {
                key: "training.init.radius".into(),
                expected: format!("a number > 0, got {radius}"),
            });
        }
        let shapes = self.layer_shapes();
        let last = shapes.len() - 1;
        let first = params.len();
        for (l, &(fan_in, fan_out)) in shapes.iter().enumerate() {
            let (w, b) = match init {
                Init::Default => {
                    let bound = 1.0 / (fan_in as f32).sqrt();
                    let mut u = || rng.random_range(-bound..=bound);
                    (
                        Array2::from_shape_simple_fn((fan_in, fan_out), &mut u),
                        Array2::from_shape_simple_fn((1, fan_out), u),
                    )
                }
                Init::Geometric { radius } if l == last => {
                    let mean = (std::f32::consts::PI / fan_in as f32).sqrt();
                    let w = Array2::from_shape_simple_fn((fan_in, fan_out), || mean + 1e-4 * normal(rng));
                    (w, Array2::from_elem((1, fan_out), -radius))
                }
                Init::Geometric { .. } => {
                    let std = (2.0 / fan_out as f32).sqrt();
                    let mut w = Array2::from_shape_simple_fn((fan_in, fan_out), || std * normal(rng));
                    // Rows that read the network's input: all of layer 0's, the appended block of a skip layer's.
                    let input_rows =
                        if l == 0 { Some(0) } else { self.skips.contains(&l).then(|| fan_in - self.inputs) };
                    if let Some(start) = input_rows {
                        for j in (0..self.inputs).filter(|j| !raw_inputs.contains(j)) {
                            w.row_mut(start + j).fill(0.0);
                        }
                    }
                    (w, Array2::zeros((1, fan_out)))
                }
            };
            let clash = |e: nsr_autodiff::Error| Error::Config { key: prefix.into(), expected: e.to_string() };
            params.add(weight_name(prefix, l), w).map_err(clash)?;
            params.add(bias_name(prefix, l), b).map_err(clash)?;
        }
        Ok(first..params.len())
    }

    /// The network on a tape: outputs (`N x outputs`) at inputs `x` (`N x inputs`), weights `w` (`w0, b0, ...`, as
    /// leaves or constants).
    pub fn forward_var<T: Real>(&self, w: &[Var<T>], x: &Var<T>) -> Var<T> {
        assert_eq!(w.len(), self.param_count(), "one weight and one bias per layer");
        let mut h = x.clone();
        for l in 0..=self.hidden_layers {
            if self.skips.contains(&l) {
                h = concat(&[&h, x], 1);
            }
            let last = l == self.hidden_layers;
            h = match self.activation {
                Activation::Relu => h.linear(&w[2 * l], &w[2 * l + 1], !last),
                Activation::Softplus { beta } => {
                    let z = h.linear(&w[2 * l], &w[2 * l + 1], false);
                    if last { z } else { z.softplus(T::from_f64(beta as f64)) }
                }
            };
        }
        h
    }

    /// The network on a tape as [`Mlp::forward_var`] defines it, evaluated the fast way where there is one: with
    /// ReLU, one tape op ([`nsr_autodiff::relu_mlp`]: for `f32` the fused forward and first-order backward on the
    /// packed kernels, its recorded backward and `f64` op by op); otherwise [`Mlp::forward_var`] itself.
    pub fn forward_fused<T: Real>(&self, w: &[Var<T>], x: &Var<T>) -> Var<T> {
        assert_eq!(w.len(), self.param_count(), "one weight and one bias per layer");
        match self.activation {
            Activation::Relu => relu_mlp(x, w, &self.skips),
            Activation::Softplus { .. } => self.forward_var(w, x),
        }
    }

    /// The weights `w0, b0, w1, b1, ...` as the fused ReLU passes of `nsr_autodiff::fused` take them.
    pub fn relu_mlp<'a>(&'a self, weights: impl IntoIterator<Item = &'a Array2<f32>>) -> ReluMlp<'a> {
        let weights: Vec<&Array2<f32>> = weights.into_iter().collect();
        assert_eq!(weights.len(), self.param_count(), "one weight and one bias per layer");
        let layers = weights
            .chunks_exact(2)
            .map(|wb| (wb[0].view(), wb[1].as_slice().expect("biases are standard layout")))
            .collect();
        ReluMlp { layers, skips: &self.skips }
    }
}

/// One standard normal sample (Box-Muller; two uniforms per sample keeps it stateless).
fn normal<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::Tape;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    fn mlp(skips: Vec<usize>) -> Mlp {
        Mlp { inputs: 5, outputs: 2, hidden_layers: 3, hidden_width: 8, skips, activation: Activation::Relu }
    }

    #[test]
    fn shapes_names_and_positions() {
        let m = mlp(vec![2]);
        assert_eq!(m.layer_shapes(), [(5, 8), (8, 8), (13, 8), (8, 2)]);
        let mut params = ParamSet::new();
        params.add("other", Array2::zeros((1, 1))).unwrap();
        let range = m.add_params("color.", Init::Default, 0..5, &mut params, &mut Pcg64::seed_from_u64(0)).unwrap();
        assert_eq!(range, 1..9);
        assert_eq!(params.at(1).name(), "color.layers.0.weight");
        assert_eq!(params.get("color.layers.3.bias").unwrap().value().dim(), (1, 2));
        let again = m.add_params("color.", Init::Default, 0..5, &mut params, &mut Pcg64::seed_from_u64(0));
        assert!(again.is_err(), "names must be unique in a set");
    }

    #[test]
    fn geometric_init_keeps_only_the_raw_inputs_live() {
        let m = mlp(vec![2]);
        let mut params = ParamSet::new();
        let init = Init::Geometric { radius: 0.5 };
        m.add_params("", init, 3..5, &mut params, &mut Pcg64::seed_from_u64(1)).unwrap();
        let w0 = params.get("layers.0.weight").unwrap().value();
        let w2 = params.get("layers.2.weight").unwrap().value();
        for j in 0..5 {
            let live = (3..5).contains(&j);
            assert_eq!(w0.row(j).iter().any(|&v| v != 0.0), live, "layer 0, input {j}");
            assert_eq!(w2.row(8 + j).iter().any(|&v| v != 0.0), live, "skip layer 2, input {j}");
        }
        assert!(params.get("layers.3.bias").unwrap().value().iter().all(|&b| b == -0.5));
        let bad = m.add_params("x.", Init::Geometric { radius: 0.0 }, 3..5, &mut params, &mut Pcg64::seed_from_u64(1));
        assert!(bad.unwrap_err().to_string().contains("training.init.radius"));
    }

    /// `forward_fused` and `forward_var` on one network: the output and the gradients of `sum(c y)` with respect to
    /// the input and every parameter, as plain arrays.
    fn both<T: Real>(m: &Mlp, params: &ParamSet<f32>, x: &Array2<f32>, c: &Array2<f32>) -> [Vec<Array2<T>>; 2] {
        let cast = |a: &Array2<f32>| a.mapv(|v| T::from_f64(f64::from(v)));
        [true, false].map(|fused| {
            let tape = Tape::<T>::new();
            let w: Vec<Var<T>> = params.iter().map(|p| tape.var(cast(p.value()))).collect();
            let xv = tape.var(cast(x));
            let y = if fused { m.forward_fused(&w, &xv) } else { m.forward_var(&w, &xv) };
            let loss = y.mul(&tape.constant(cast(c))).sum();
            let wrt: Vec<&Var<T>> = std::iter::once(&xv).chain(&w).collect();
            let grads = nsr_autodiff::grad(&[&loss], &wrt, false).unwrap();
            std::iter::once(y.value().clone()).chain(grads.iter().map(|g| g.value().clone())).collect()
        })
    }

    #[test]
    fn fused_forward_is_forward_var() {
        // The ReLU MLP op against the op-by-op network: both sum the same products (bitwise equal hidden layers,
        // so equal ReLU masks) in different orders. Each entry is a sum of at most m = N + sum k ~ 330 terms,
        // whose rounding errors stay below ~8 sqrt(m) u of the summed magnitudes (Higham and Mary's probabilistic
        // bound, lambda = 8): 9e-6; norm-wise against the largest entry (terms of both signs) 1e-4 holds with
        // margin (measured below 1e-6), while a misplaced skip or a dropped bias moves them by O(1). In f64 the
        // op is the op-by-op network, so there they agree exactly. A softplus network takes forward_var itself.
        let mut rng = Pcg64::seed_from_u64(9);
        let m = mlp(vec![2]);
        let mut params = ParamSet::new();
        m.add_params("", Init::Default, 0..5, &mut params, &mut rng).unwrap();
        let x = Array2::from_shape_simple_fn((300, 5), || rng.random_range(-1.0f32..1.0));
        let c = Array2::from_shape_simple_fn((300, 2), || rng.random_range(-1.0f32..1.0));
        let [fused, tape] = both::<f32>(&m, &params, &x, &c);
        for (i, (a, b)) in fused.iter().zip(&tape).enumerate() {
            let scale = b.iter().fold(0.0f32, |s, v| s.max(v.abs()));
            let err = a.iter().zip(b).fold(0.0f32, |e, (p, q)| e.max((p - q).abs()));
            assert!(scale > 0.0 && err <= 1e-4 * scale, "result {i}: fused vs tape {err} (scale {scale})");
        }
        let [fused, tape] = both::<f64>(&m, &params, &x, &c);
        assert_eq!(fused, tape, "f64 takes the op-by-op network");
        let soft = Mlp { activation: Activation::Softplus { beta: 10.0 }, ..m };
        let [fused, tape] = both::<f32>(&soft, &params, &x, &c);
        assert_eq!(fused, tape, "softplus takes forward_var");
    }

    #[test]
    fn tape_forward_is_the_layer_formula() {
        // y = relu([relu(x W0 + b0), x] W1 + b1) W2 + b2, written out by hand for one row.
        let m = Mlp { inputs: 2, outputs: 1, hidden_layers: 2, hidden_width: 3, skips: vec![1], ..mlp(vec![]) };
        let mut params = ParamSet::new();
        m.add_params("", Init::Default, 0..2, &mut params, &mut Pcg64::seed_from_u64(3)).unwrap();
        let w: Vec<Array2<f32>> = params.iter().map(|p| p.value().clone()).collect();
        let x = [0.3f32, -0.7];
        let layer = |input: &[f32], w: &Array2<f32>, b: &Array2<f32>, relu: bool| -> Vec<f32> {
            (0..w.ncols())
                .map(|o| {
                    let z = b[[0, o]] + input.iter().enumerate().map(|(i, v)| v * w[[i, o]]).sum::<f32>();
                    if relu { z.max(0.0) } else { z }
                })
                .collect()
        };
        let h0 = layer(&x, &w[0], &w[1], true);
        let h1 = layer(&[h0, x.to_vec()].concat(), &w[2], &w[3], true);
        let y = layer(&h1, &w[4], &w[5], false)[0];
        let tape = Tape::<f32>::new();
        let leaves = params.leaves(&tape);
        let out = m.forward_var(&leaves, &tape.constant(Array2::from_shape_vec((1, 2), x.to_vec()).unwrap()));
        assert!((out.item() - y).abs() <= 1e-6 * y.abs().max(1.0), "{} vs {y}", out.item());
    }
}
