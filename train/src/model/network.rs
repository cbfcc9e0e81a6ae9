//! The distance network: the harmonic encoding followed by an [`Mlp`] with a scalar output.
//!
//! Its parameters are the MLP's under no prefix (`layers.{l}.weight`, `layers.{l}.bias` for `l = 0 ..=
//! hidden_layers`): the names checkpoints store.

use super::{Activation, Harmonic, HashGrid, Init, Mlp, PointEncoding, TABLE_NAME};
use crate::{Error, Result};
use nsr_autodiff::fused::ReluMlp;
use nsr_autodiff::{ParamSet, Real, Var};
use rand::Rng;
use serde::{Deserialize, Serialize};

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
    /// A hash grid whose features come before the harmonic encoding (its table is the first parameter).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hash_grid: Option<HashGrid>,
}

impl NetworkConfig {
    /// The SPEC `points` network: 4 frequencies, 6 x 128 ReLU, no skips.
    pub fn spec_points() -> Self {
        Self {
            harmonic_freqs: 4,
            hidden_layers: 6,
            hidden_width: 128,
            skips: Vec::new(),
            activation: Activation::Relu,
            hash_grid: None,
        }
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
        if let Some(grid) = &self.hash_grid {
            grid.validate(&format!("{prefix}.hash_grid"))?;
        }
        if let Activation::Softplus { beta } = self.activation
            && !(beta.is_finite() && beta > 0.0)
        {
            return bad("activation.beta", format!("a finite number > 0, got {beta}"));
        }
        Ok(())
    }

    /// The harmonic part of the input encoding (all of it without a hash grid).
    pub fn encoding(&self) -> Harmonic {
        Harmonic { freqs: self.harmonic_freqs }
    }

    /// The whole input encoding.
    pub fn point_encoding(&self) -> PointEncoding {
        PointEncoding { harmonic: self.encoding(), hash: self.hash_grid.clone() }
    }

    /// The MLP after the encoding.
    pub fn mlp(&self) -> Mlp {
        Mlp {
            inputs: self.point_encoding().width(),
            outputs: 1,
            hidden_layers: self.hidden_layers,
            hidden_width: self.hidden_width,
            skips: self.skips.clone(),
            activation: self.activation,
        }
    }

    /// Multiply-adds of one point's forward pass (the MLP's; the encoding is a few sines per point).
    pub fn forward_macs(&self) -> usize {
        self.mlp().forward_macs()
    }
}

/// A distance network: its shape and its parameters (the hash grid's table if it has one, then `w0, b0, w1, b1,
/// ...`).
pub struct SdfNetwork {
    /// The shape.
    pub config: NetworkConfig,
    /// The MLP after the encoding (derived from `config`).
    pub mlp: Mlp,
    /// The parameters, in layer order.
    pub params: ParamSet<f32>,
}

impl SdfNetwork {
    /// A network with freshly initialised weights.
    pub fn new<R: Rng + ?Sized>(config: NetworkConfig, init: Init, rng: &mut R) -> Result<Self> {
        config.validate("implicit_function")?;
        let mlp = config.mlp();
        let mut params = ParamSet::new();
        if let Some(grid) = &config.hash_grid {
            params.add_sparse(TABLE_NAME, grid.init_table(rng)).expect("the first parameter");
        }
        // The encoding's last three features are the raw coordinates.
        let f = mlp.inputs;
        mlp.add_params("", init, f - 3..f, &mut params, rng)?;
        Ok(Self { config, mlp, params })
    }

    /// The weights as the fused ReLU passes take them.
    pub fn relu_mlp(&self) -> ReluMlp<'_> {
        self.mlp.relu_mlp(self.params.iter().skip(self.config.point_encoding().params()).map(|p| p.value()))
    }
}

/// The network on a tape: distances (`N x 1`) at points `x` (`N x 3`) with weights `w` (`w0, b0, ...`, as leaves
/// or constants). Generic over the float so f64 gradient checks run the same code.
pub fn forward_var<T: Real + 'static>(config: &NetworkConfig, w: &[Var<T>], x: &Var<T>) -> Var<T> {
    let encoding = config.point_encoding();
    let k = encoding.params();
    config.mlp().forward_var(&w[k..], &encoding.encode_var(&w[..k], x))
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
        assert_eq!(net.mlp.layer_shapes()[3], (155, 128));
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
