//! The `points` job's configuration, in the course's section and key names (`data`, `renderer`, `training`,
//! `implicit_function`) plus the toolkit's additions (`cameras`), each with its default. `renderer`, `cameras`
//! and `training` are the sections every job shares ([`nsr_render::config`], [`crate::config`]).

use crate::config::{TrainingConfig, data_dir};
use crate::model::{Activation, NetworkConfig};
use crate::{Error, Result};
use nsr_render::config::{CamerasSection, SphereTracingSection};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A `type: train_points` config.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointsConfig {
    /// Seed of every random choice (initialisation, batches, random points).
    pub seed: u64,
    /// The job type (`train_points`).
    #[serde(rename = "type")]
    pub kind: String,
    /// The cloud and the renders' size.
    pub data: DataConfig,
    /// The sphere tracer's settings for the turntable renders (shading: `headlight` unless set).
    pub renderer: SphereTracingSection,
    /// The preview turntables (default: the SPEC point-cloud cameras, R = 3, f = 2, up y).
    #[serde(default, skip_serializing_if = "is_default")]
    pub cameras: CamerasSection,
    /// The optimisation.
    pub training: TrainingConfig,
    /// The network.
    pub implicit_function: ImplicitConfig,
    /// Accepted so the course's configs load; the fit needs no sampler.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampler: Option<serde_json::Value>,
}

/// Where the cloud comes from.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// `[width, height]` of the renders.
    pub image_size: [usize; 2],
    /// The cloud file (`.npz`, `.npy`, `.ply`, `.xyz`), relative to `data_dir` unless absolute.
    pub point_cloud_path: PathBuf,
    /// Folder of the data; empty means `$NSR_DATA`, else `../shared/data`.
    #[serde(default)]
    pub data_dir: PathBuf,
    /// Array holding the points in an `.npz`.
    #[serde(default = "default_key")]
    pub npz_key: String,
    /// Array holding per-point normals in an `.npz`, if any.
    #[serde(default)]
    pub npz_normals_key: Option<String>,
    /// Train on every `train_stride`-th point from `train_offset` (the course: `verts[::2]`); the points in
    /// between, `verts[1::2]`, are held out for the Chamfer distance when the stride is 2.
    #[serde(default = "two")]
    pub train_stride: usize,
    /// First training point.
    #[serde(default)]
    pub train_offset: usize,
}

/// The course's `implicit_function` section for a neural surface.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImplicitConfig {
    /// `neural_surface`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Harmonic frequencies of the encoding.
    pub n_harmonic_functions_xyz: usize,
    /// Hidden layers of the distance MLP.
    pub n_layers_distance: usize,
    /// Their width.
    pub n_hidden_neurons_distance: usize,
    /// Hidden layers whose input gets the encoding appended.
    #[serde(default)]
    pub append_distance: Vec<usize>,
    /// Hidden non-linearity.
    #[serde(default = "relu")]
    pub activation: Activation,
    /// Accepted so the course's configs load (the colour head is VolSDF's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_layers_color: Option<usize>,
    /// Accepted so the course's configs load.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_hidden_neurons_color: Option<usize>,
    /// Accepted so the course's configs load.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub append_color: Option<Vec<usize>>,
}

fn default_key() -> String {
    "verts".into()
}
fn two() -> usize {
    2
}
fn relu() -> Activation {
    Activation::Relu
}
fn is_default(c: &CamerasSection) -> bool {
    *c == CamerasSection::default()
}

impl ImplicitConfig {
    /// The network this section describes.
    pub fn network(&self) -> NetworkConfig {
        NetworkConfig {
            harmonic_freqs: self.n_harmonic_functions_xyz,
            hidden_layers: self.n_layers_distance,
            hidden_width: self.n_hidden_neurons_distance,
            skips: self.append_distance.clone(),
            activation: self.activation,
            hash_grid: None,
        }
    }
}

impl PointsConfig {
    /// Checks every range, naming the key of the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, expected: String| Err(Error::Config { key: key.into(), expected });
        let [w, h] = self.data.image_size;
        if w == 0 || h == 0 {
            return bad("data.image_size", format!("two integers > 0, got [{w}, {h}]"));
        }
        if self.data.train_stride == 0 {
            return bad("data.train_stride", "an integer >= 1".into());
        }
        if self.implicit_function.kind != "neural_surface" {
            return bad("implicit_function.type", format!("neural_surface, got {}", self.implicit_function.kind));
        }
        self.training.validate()?;
        self.implicit_function.network().validate("implicit_function")
    }

    /// The cloud file: `data.point_cloud_path` in the data folder ([`data_dir`]).
    pub fn cloud_path(&self) -> PathBuf {
        data_dir(&self.data.data_dir).join(&self.data.point_cloud_path)
    }
}
