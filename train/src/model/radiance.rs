//! The networks of image training (VolSDF, NeuS and NeRF): a trunk and a colour head, both the generic [`Mlp`].
//!
//! The **trunk** encodes the point harmonically and runs an MLP whose first output is the geometry value (a signed
//! distance for VolSDF and NeuS, a raw density for NeRF) and whose other `feature_width` outputs are a feature.
//! The **colour head** runs an MLP on the feature and, optionally, the harmonic encoding of the view direction
//! (NeRF, IDR) and the unit normal (IDR, VolSDF), then a sigmoid. Parameters: the trunk's under no prefix
//! (`layers.{l}.weight`, as the points network's), the colour head's under `color.`.
//!
//! The trunk's geometry output alone is a distance network ([`RadianceNetwork::distance_network`]), so meshing and
//! sphere tracing take a trained VolSDF model as they take a points fit.

use super::{Activation, Harmonic, HashGrid, Init, Mlp, NetworkConfig, PointEncoding, SdfNetwork, TABLE_NAME};
use crate::{Error, Result};
use nsr_autodiff::ndarray::{Array2, s};
use nsr_autodiff::{ParamSet, Real, Var, concat, grad};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// The shape of a [`RadianceNetwork`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadianceConfig {
    /// Harmonic frequencies of the point's encoding.
    pub harmonic_freqs: usize,
    /// Hidden layers of the trunk.
    pub trunk_layers: usize,
    /// Their width.
    pub trunk_width: usize,
    /// Trunk layers whose input gets the encoding appended.
    pub trunk_skips: Vec<usize>,
    /// Width of the feature the trunk hands to the colour head.
    pub feature_width: usize,
    /// Hidden non-linearity of both MLPs.
    pub activation: Activation,
    /// Hidden layers of the colour head.
    pub colour_layers: usize,
    /// Their width.
    pub colour_width: usize,
    /// Colour-head layers whose input gets the head's input appended.
    pub colour_skips: Vec<usize>,
    /// Harmonic frequencies of the view direction given to the colour head (`None`: the direction is not an input).
    pub direction_freqs: Option<usize>,
    /// Whether the colour head sees the unit normal (the normalised gradient of the geometry).
    pub normal_input: bool,
    /// A hash grid whose features come before the point's harmonic encoding (its table is the first parameter).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hash_grid: Option<HashGrid>,
}

impl RadianceConfig {
    /// The SPEC `volsdf` networks: 6 frequencies, trunk 6 x 128 with a 128-wide feature, colour 2 x 128 on the
    /// feature, ReLU.
    pub fn spec_volsdf() -> Self {
        Self {
            harmonic_freqs: 6,
            trunk_layers: 6,
            trunk_width: 128,
            trunk_skips: Vec::new(),
            feature_width: 128,
            activation: Activation::Relu,
            colour_layers: 2,
            colour_width: 128,
            colour_skips: Vec::new(),
            direction_freqs: None,
            normal_input: false,
            hash_grid: None,
        }
    }

    /// The harmonic part of the point's encoding (all of it without a hash grid).
    pub fn encoding(&self) -> Harmonic {
        Harmonic { freqs: self.harmonic_freqs }
    }

    /// The point's whole encoding.
    pub fn point_encoding(&self) -> PointEncoding {
        PointEncoding { harmonic: self.encoding(), hash: self.hash_grid.clone() }
    }

    /// The trunk's MLP (its first output the geometry, then the feature).
    pub fn trunk(&self) -> Mlp {
        Mlp {
            inputs: self.point_encoding().width(),
            outputs: 1 + self.feature_width,
            hidden_layers: self.trunk_layers,
            hidden_width: self.trunk_width,
            skips: self.trunk_skips.clone(),
            activation: self.activation,
        }
    }

    /// The colour head's MLP.
    pub fn colour(&self) -> Mlp {
        let direction = self.direction_freqs.map_or(0, |f| Harmonic { freqs: f }.width());
        Mlp {
            inputs: self.feature_width + direction + if self.normal_input { 3 } else { 0 },
            outputs: 3,
            hidden_layers: self.colour_layers,
            hidden_width: self.colour_width,
            skips: self.colour_skips.clone(),
            activation: self.activation,
        }
    }

    /// The trunk's geometry output as a distance network's shape.
    pub fn distance(&self) -> NetworkConfig {
        NetworkConfig {
            harmonic_freqs: self.harmonic_freqs,
            hidden_layers: self.trunk_layers,
            hidden_width: self.trunk_width,
            skips: self.trunk_skips.clone(),
            activation: self.activation,
            hash_grid: self.hash_grid.clone(),
        }
    }

    /// Checks the ranges, naming the course's config keys under `prefix` (`implicit_function`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        self.distance().validate(prefix)?;
        let bad = |key: &str, expected: String| Err(Error::Config { key: format!("{prefix}.{key}"), expected });
        if self.colour_width == 0 {
            return bad("n_hidden_neurons_color", "a width >= 1".into());
        }
        if let Some(&s) = self.colour_skips.iter().find(|&&s| s == 0 || s >= self.colour_layers) {
            return bad("append_color", format!("hidden layer indices in 1..{}, got {s}", self.colour_layers));
        }
        if self.direction_freqs.is_some_and(|f| f > 20) {
            return bad("n_harmonic_functions_dir", "at most 20".into());
        }
        if self.feature_width == 0 && self.direction_freqs.is_none() && !self.normal_input {
            return bad("feature_width", "a width >= 1 (or another colour input)".into());
        }
        Ok(())
    }
}

/// The geometry value and colour at a batch of points, on a tape.
pub struct RadianceOutput<T: Real> {
    /// `N x 1`: signed distance (or raw density).
    pub geometry: Var<T>,
    /// `N x 3` in `(0, 1)`.
    pub colour: Var<T>,
}

/// The two MLPs of a [`RadianceConfig`] and where their parameters sit in the network's set: everything the
/// forward pass needs besides the weights, so a frozen copy of the weights evaluates the same function.
#[derive(Clone, Debug, PartialEq)]
pub struct RadianceLayout {
    /// The shape.
    pub config: RadianceConfig,
    /// The trunk's MLP.
    pub trunk: Mlp,
    /// The colour head's MLP.
    pub colour: Mlp,
    trunk_params: Range<usize>,
    colour_params: Range<usize>,
}

impl RadianceLayout {
    /// Geometry and colour at `points` seen along unit `dirs` (`N x 3` each, on the tape of `w`), with `w` the
    /// network's parameters in order (leaves or constants). With a normal input, `points` must be tracked: the
    /// normal is the gradient of the geometry with respect to it, recorded so the loss reaches the weights
    /// through it.
    pub fn forward_var<T: Real + 'static>(&self, w: &[Var<T>], points: &Var<T>, dirs: &Var<T>) -> RadianceOutput<T> {
        let cfg = &self.config;
        let out = self.trunk_var(w, points);
        let geometry = out.slice(1, 0, 1);
        let mut inputs = vec![out.slice(1, 1, 1 + cfg.feature_width)];
        if let Some(freqs) = cfg.direction_freqs {
            inputs.push(Harmonic { freqs }.encode_var(dirs));
        }
        if cfg.normal_input {
            let [g] = grad(&[&geometry.sum()], &[points], true).expect("points on the tape").try_into().expect("one");
            let len = g.norm(1).maximum(&g.tape().scalar(T::from_f64(1e-12)));
            inputs.push(g.div(&len));
        }
        let x = concat(&inputs.iter().collect::<Vec<_>>(), 1);
        let colour = self.colour.forward_fused(&w[self.colour_params.clone()], &x).sigmoid();
        RadianceOutput { geometry, colour }
    }

    /// The geometry value alone (`N x 1`) at `points`: the trunk without the colour head.
    pub fn geometry_var<T: Real + 'static>(&self, w: &[Var<T>], points: &Var<T>) -> Var<T> {
        self.trunk_var(w, points).slice(1, 0, 1)
    }

    /// The trunk's outputs at `points`: the encoding (with its table, the parameters before the trunk's) and the
    /// MLP.
    fn trunk_var<T: Real + 'static>(&self, w: &[Var<T>], points: &Var<T>) -> Var<T> {
        let encoded = self.config.point_encoding().encode_var(&w[..self.trunk_params.start], points);
        self.trunk.forward_fused(&w[self.trunk_params.clone()], &encoded)
    }

    /// Positions of the trunk's and the colour head's parameters.
    pub fn param_ranges(&self) -> (Range<usize>, Range<usize>) {
        (self.trunk_params.clone(), self.colour_params.clone())
    }
}

/// A trunk and a colour head with their parameters.
pub struct RadianceNetwork {
    /// The MLPs and where their parameters are.
    pub layout: RadianceLayout,
    /// Every parameter, the trunk's first.
    pub params: ParamSet<f32>,
}

/// Prefix of the colour head's parameter names.
pub const COLOUR_PREFIX: &str = "color.";

impl RadianceNetwork {
    /// Fresh networks: the trunk initialised by `init` (geometric: the distance to a sphere), the colour head by
    /// PyTorch's default.
    pub fn new<R: Rng + ?Sized>(config: RadianceConfig, init: Init, rng: &mut R) -> Result<Self> {
        config.validate("implicit_function")?;
        let (trunk, colour) = (config.trunk(), config.colour());
        let mut params = ParamSet::new();
        if let Some(grid) = &config.hash_grid {
            params.add_sparse(TABLE_NAME, grid.init_table(rng)).expect("the first parameter");
        }
        let f = trunk.inputs;
        let trunk_params = trunk.add_params("", init, f - 3..f, &mut params, rng)?;
        let colour_params = colour.add_params(COLOUR_PREFIX, Init::Default, 0..0, &mut params, rng)?;
        Ok(Self { layout: RadianceLayout { config, trunk, colour, trunk_params, colour_params }, params })
    }

    /// The shape.
    pub fn config(&self) -> &RadianceConfig {
        &self.layout.config
    }

    /// [`RadianceLayout::forward_var`].
    pub fn forward_var<T: Real + 'static>(&self, w: &[Var<T>], points: &Var<T>, dirs: &Var<T>) -> RadianceOutput<T> {
        self.layout.forward_var(w, points, dirs)
    }

    /// The trunk's geometry output alone as a distance network (the last layer's first column), for meshing and
    /// sphere tracing.
    pub fn distance_network(&self) -> SdfNetwork {
        let config = self.layout.config.distance();
        let mlp = config.mlp();
        let mut params = ParamSet::new();
        let trunk: Vec<_> = self.params.iter().take(self.layout.trunk_params.end).collect();
        let last = trunk.len() - 2;
        for (k, p) in trunk.into_iter().enumerate() {
            let value = if k >= last { p.value().slice(s![.., 0..1]).to_owned() } else { p.value().clone() };
            params.add(p.name(), value).expect("names unique in the source set");
        }
        SdfNetwork { config, mlp, params }
    }

    /// This network's parameter values in order (for evaluation without a tape).
    pub fn values(&self) -> Vec<Array2<f32>> {
        self.params.iter().map(|p| p.value().clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_autodiff::Tape;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    fn small(direction_freqs: Option<usize>, normal_input: bool) -> RadianceConfig {
        RadianceConfig {
            harmonic_freqs: 2,
            trunk_layers: 2,
            trunk_width: 16,
            feature_width: 8,
            colour_layers: 1,
            colour_width: 12,
            direction_freqs,
            normal_input,
            ..RadianceConfig::spec_volsdf()
        }
    }

    #[test]
    fn shapes_names_and_the_distance_network() {
        let net =
            RadianceNetwork::new(small(Some(2), true), Init::Geometric { radius: 0.5 }, &mut Pcg64::seed_from_u64(1))
                .unwrap();
        assert_eq!(net.layout.trunk.layer_shapes(), [(15, 16), (16, 16), (16, 9)]);
        assert_eq!(net.layout.colour.layer_shapes(), [(8 + 15 + 3, 12), (12, 3)]);
        assert!(net.params.get("color.layers.1.bias").is_ok() && net.params.get("layers.2.weight").is_ok());
        let tape = Tape::<f32>::new();
        let w = net.params.leaves(&tape);
        let x = tape.var(Array2::from_shape_fn((5, 3), |(i, j)| 0.1 * (i as f32) - 0.2 * j as f32));
        let d = tape.constant(Array2::from_shape_fn((5, 3), |(_, j)| if j == 2 { 1.0 } else { 0.0 }));
        let out = net.forward_var(&w, &x, &d);
        assert_eq!((out.geometry.shape(), out.colour.shape()), ((5, 1), (5, 3)));
        assert!(out.colour.value().iter().all(|&c| c > 0.0 && c < 1.0));
        // The distance network computes the trunk's first output, exactly.
        let sdf = net.distance_network();
        let wd = sdf.params.leaves(&tape);
        let dist = super::super::forward_var(&sdf.config, &wd, &x);
        assert_eq!(dist.value(), out.geometry.value());
    }

    #[test]
    fn bad_colour_shapes_name_their_key() {
        let cfg = RadianceConfig { colour_skips: vec![3], ..small(None, false) };
        let e = RadianceNetwork::new(cfg, Init::Default, &mut Pcg64::seed_from_u64(0)).err().unwrap().to_string();
        assert!(e.contains("implicit_function.append_color"), "{e}");
    }
}
