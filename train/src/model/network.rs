//! The distance network: harmonic encoding, an MLP with optional input skips, a linear scalar output.
//!
//! Parameters are named `layers.{l}.weight` (`in x out`, so `y = x W + b`; the transpose of PyTorch's
//! `nn.Linear.weight`) and `layers.{l}.bias` (`1 x out`) for `l = 0 ..= hidden_layers`, the last being the output
//! layer. These names are what checkpoints store. A layer `l` listed in `skips` takes `[h, encoding]` (hidden
//! first), as the course's `MLPWithInputSkips` does.

use super::Harmonic;
use crate::{Error, Result};
use nsr_autodiff::fused::ReluMlp;
use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{ParamSet, Real, Var, concat};
use rand::Rng;
use serde::{Deserialize, Serialize};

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

/// The network's shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkConfig {
    /// Harmonic frequencies of the input encoding.
    pub harmonic_freqs: usize,
    /// Hidden layers.
    pub hidden_layers: usize,
    /// Width of every hidden layer.
    pub hidden_width: usize,
    /// Hidden layers (1 ..) whose input is the previous layer's output with the encoding appended.
    pub skips: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
}

impl NetworkConfig {
    /// The SPEC `points` network: 4 frequencies, 6 x 128 ReLU, no skips.
    pub fn spec_points() -> Self {
        Self { harmonic_freqs: 4, hidden_layers: 6, hidden_width: 128, skips: Vec::new(), activation: Activation::Relu }
    }

    /// Checks the ranges, naming the config key (under `prefix`) of the first bad value.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let bad = |key: &str, expected: String| Err(Error::Config { key: format!("{prefix}.{key}"), expected });
        if self.hidden_layers == 0 {
            return bad("n_layers_distance", "at least 1 hidden layer".into());
        }
        if self.hidden_width == 0 {
            return bad("n_hidden_neurons_distance", "a width >= 1".into());
        }
        if self.harmonic_freqs > 20 {
            return bad(
                "n_harmonic_functions_xyz",
                format!("at most 20 (2^19 already aliases f32), got {}", self.harmonic_freqs),
            );
        }
        if let Some(&s) = self.skips.iter().find(|&&s| s == 0 || s >= self.hidden_layers) {
            return bad("append_distance", format!("hidden layer indices in 1..{}, got {s}", self.hidden_layers));
        }
        if let Activation::Softplus { beta } = self.activation
            && !(beta.is_finite() && beta > 0.0)
        {
            return bad("activation.beta", format!("a finite number > 0, got {beta}"));
        }
        Ok(())
    }

    /// The input encoding.
    pub fn encoding(&self) -> Harmonic {
        Harmonic { freqs: self.harmonic_freqs }
    }

    /// `(fan_in, fan_out)` of every layer, the output layer last.
    pub fn layer_shapes(&self) -> Vec<(usize, usize)> {
        let f = self.encoding().width();
        (0..=self.hidden_layers)
            .map(|l| {
                let fan_in = if l == 0 { f } else { self.hidden_width + if self.skips.contains(&l) { f } else { 0 } };
                (fan_in, if l == self.hidden_layers { 1 } else { self.hidden_width })
            })
            .collect()
    }

    /// Multiply-adds of one point's forward pass.
    pub fn forward_macs(&self) -> usize {
        self.layer_shapes().iter().map(|(i, o)| i * o).sum()
    }
}

/// Name of layer `l`'s weight.
pub fn weight_name(l: usize) -> String {
    format!("layers.{l}.weight")
}

/// Name of layer `l`'s bias.
pub fn bias_name(l: usize) -> String {
    format!("layers.{l}.bias")
}

/// A distance network: its shape and its parameters (`w0, b0, w1, b1, ...`).
pub struct SdfNetwork {
    /// The shape.
    pub config: NetworkConfig,
    /// The parameters, in layer order.
    pub params: ParamSet<f32>,
}

impl SdfNetwork {
    /// A network with freshly initialised weights.
    pub fn new<R: Rng + ?Sized>(config: NetworkConfig, init: Init, rng: &mut R) -> Result<Self> {
        config.validate("implicit_function")?;
        if let Init::Geometric { radius } = init
            && !(radius.is_finite() && radius > 0.0)
        {
            return Err(Error::Config {
                key: "training.init.radius".into(),
                expected: format!("a number > 0, got {radius}"),
            });
        }
        let shapes = config.layer_shapes();
        let last = shapes.len() - 1;
        let f = config.encoding().width();
        let mut params = ParamSet::new();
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
                    let w = Array2::from_shape_simple_fn((fan_in, 1), || mean + 1e-4 * normal(rng));
                    (w, Array2::from_elem((1, 1), -radius))
                }
                Init::Geometric { .. } => {
                    let std = (2.0 / fan_out as f32).sqrt();
                    let mut w = Array2::from_shape_simple_fn((fan_in, fan_out), || std * normal(rng));
                    // Only the raw coordinates (the encoding's last 3 features) start live: the sin/cos features
                    // would add high-frequency noise to the initial sphere (the NeuS/VolSDF treatment of encodings).
                    let encoded = if l == 0 {
                        0..f - 3
                    } else if config.skips.contains(&l) {
                        fan_in - f..fan_in - 3
                    } else {
                        0..0
                    };
                    for r in encoded {
                        w.row_mut(r).fill(0.0);
                    }
                    (w, Array2::zeros((1, fan_out)))
                }
            };
            params.add(weight_name(l), w).expect("fresh names");
            params.add(bias_name(l), b).expect("fresh names");
        }
        Ok(Self { config, params })
    }
}

/// Weights in layer order (`w0, b0, w1, b1, ...`) as the fused passes of `nsr_autodiff::fused` take them.
pub fn relu_mlp<'a>(weights: impl IntoIterator<Item = &'a Array2<f32>>, skips: &'a [usize]) -> ReluMlp<'a> {
    let weights: Vec<&Array2<f32>> = weights.into_iter().collect();
    let layers = weights
        .chunks_exact(2)
        .map(|wb| (wb[0].view(), wb[1].as_slice().expect("biases are standard layout")))
        .collect();
    ReluMlp { layers, skips }
}

/// One standard normal sample (Box-Muller; two uniforms per sample keeps it stateless).
fn normal<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// The network on a tape: distances (`N x 1`) at points `x` (`N x 3`) with weights `w` (`w0, b0, ...`, as leaves
/// or constants). Generic over the float so f64 gradient checks run the same code.
pub fn forward_var<T: Real>(config: &NetworkConfig, w: &[Var<T>], x: &Var<T>) -> Var<T> {
    let e = config.encoding().encode_var(x);
    let mut h = e.clone();
    for l in 0..=config.hidden_layers {
        if config.skips.contains(&l) {
            h = concat(&[&h, &e], 1);
        }
        let last = l == config.hidden_layers;
        h = match config.activation {
            Activation::Relu => h.linear(&w[2 * l], &w[2 * l + 1], !last),
            Activation::Softplus { beta } => {
                let z = h.linear(&w[2 * l], &w[2 * l + 1], false);
                if last { z } else { z.softplus(T::from_f64(beta as f64)) }
            }
        };
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::Tape;
    use nsr_autodiff::ndarray::Array2;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    #[test]
    fn shapes_and_names() {
        let mut cfg = NetworkConfig::spec_points();
        cfg.skips = vec![3];
        let net = SdfNetwork::new(cfg.clone(), Init::Default, &mut Pcg64::seed_from_u64(0)).unwrap();
        assert_eq!(net.params.len(), 14);
        assert_eq!(net.params.get("layers.3.weight").unwrap().value().dim(), (128 + 27, 128));
        assert_eq!(net.params.get("layers.6.weight").unwrap().value().dim(), (128, 1));
        assert_eq!(cfg.forward_macs(), 27 * 128 + 4 * 128 * 128 + 155 * 128 + 128);
    }

    #[test]
    fn geometric_init_starts_as_a_sphere() {
        let mut rng = Pcg64::seed_from_u64(2);
        let x = Array2::from_shape_simple_fn((2000, 3), || rng.random_range(-2.0f32..2.0));
        for seed in 0..4 {
            let net = SdfNetwork::new(
                NetworkConfig::spec_points(),
                Init::Geometric { radius: 1.0 },
                &mut Pcg64::seed_from_u64(seed),
            )
            .unwrap();
            let tape = Tape::new();
            let d = forward_var(&net.config, &net.params.leaves(&tape), &tape.constant(x.clone()));
            // SAL's result (d -> |p| - r) holds in expectation; at width 128 and depth 6 one draw is |p| scaled by
            // 0.74..1.15 (measured over seeds 0..3) with a direction-dependent spread of ~0.2. So: the points clearly
            // inside (|p| < 0.5) and clearly outside (|p| > 2.2) of the unit sphere are classified right, and d
            // grows with |p| at a slope near 1 (a default-initialised network is nearly constant).
            let mut wrong = 0;
            let (mut inner, mut outer) = (Vec::new(), Vec::new());
            for (p, &d) in x.outer_iter().zip(d.value().iter()) {
                let r = p.dot(&p).sqrt();
                if (r < 0.5 && d >= 0.0) || (r > 2.2 && d <= 0.0) {
                    wrong += 1;
                }
                if (1.0..1.2).contains(&r) {
                    inner.push(d);
                } else if (1.8..2.0).contains(&r) {
                    outer.push(d);
                }
            }
            let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
            let slope = (mean(&outer) - mean(&inner)) / 0.8;
            assert_eq!(wrong, 0, "seed {seed}: {wrong} points on the wrong side");
            assert!((0.6..1.4).contains(&slope), "seed {seed}: slope {slope}");
        }
    }

    #[test]
    fn bad_shapes_name_their_key() {
        let mut cfg = NetworkConfig::spec_points();
        cfg.skips = vec![6];
        let e = SdfNetwork::new(cfg, Init::Default, &mut Pcg64::seed_from_u64(0)).err().unwrap().to_string();
        assert!(e.contains("implicit_function.append_distance"), "{e}");
    }
}
