//! The `points` job's configuration, in the course's section and key names (`data`, `renderer`, `training`,
//! `implicit_function`) plus the toolkit's additions, each with its default.

use crate::model::{Activation, Init, NetworkConfig};
use crate::{Error, Result};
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
    /// The sphere tracer's settings for the turntable renders.
    pub renderer: RendererConfig,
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

/// Sphere tracing of the learned surface.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RendererConfig {
    /// `sphere_tracing`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Rays per evaluation batch.
    pub chunk_size: usize,
    /// Start of the rays.
    pub near: f32,
    /// End of the rays.
    pub far: f32,
    /// Network evaluations per ray at most.
    pub max_iters: u32,
    /// Hit threshold.
    #[serde(default = "default_eps")]
    pub eps: f32,
}

/// The optimisation.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingConfig {
    /// Epochs (passes over the training points).
    pub num_epochs: u64,
    /// Cloud points per step, and random points per step.
    pub batch_size: usize,
    /// Adam's learning rate.
    pub lr: f32,
    /// The learning rate at epoch e is `lr * lr_scheduler_gamma^(e / lr_scheduler_step_size)` (the course's
    /// `LambdaLR`, a smooth decay by gamma every step_size epochs). The course's `train_points` never steps its
    /// scheduler, so `points` reproduces it with gamma 1 (a constant rate).
    #[serde(default = "fifty")]
    pub lr_scheduler_step_size: u64,
    /// See `lr_scheduler_step_size`; absent, 1 (constant).
    #[serde(default = "one")]
    pub lr_scheduler_gamma: f32,
    /// Steps of sphere pretraining (fit `|p| - 1`) before the fit; 0 = none.
    pub pretrain_iters: u64,
    /// How the weights start.
    #[serde(default = "default_init")]
    pub init: Init,
    /// Render the turntable every this many epochs (0 = only at the end).
    pub render_interval: u64,
    /// Write a checkpoint every this many epochs (0 = only at the end).
    #[serde(default = "fifty")]
    pub checkpoint_interval: u64,
    /// Where checkpoints go; empty means `<out>/checkpoints/points`.
    #[serde(default)]
    pub checkpoint_dir: PathBuf,
    /// Continue from the checkpoint in `checkpoint_dir`, if there is one.
    #[serde(default)]
    pub resume: bool,
    /// End training after this many seconds of wall time (then checkpoint, mesh and render as at the end).
    #[serde(default)]
    pub max_seconds: Option<f64>,
    /// Training seconds (evaluations excluded) at which to mesh and measure the Chamfer distance against the
    /// held-out points (SPEC W3: 30, 60, 120, 240, 480); the results go to the summary's `timeline`.
    #[serde(default)]
    pub eval_at_seconds: Vec<f64>,
    /// Weight of the inter term.
    pub inter_weight: f32,
    /// Weight of the eikonal term.
    pub eikonal_weight: f32,
    /// Weight of the normal term (used when the cloud has normals).
    #[serde(default)]
    pub normal_weight: f32,
    /// The box random points are drawn from: `[[x0, y0, z0], [x1, y1, z1]]`.
    pub bounds: [[f32; 3]; 2],
    /// Marching-cubes resolution of the final mesh and of the Chamfer evaluation (SPEC W3: 128).
    #[serde(default = "default_mesh_resolution")]
    pub mesh_resolution: usize,
    /// Use the generic tape even where the fused step applies (for comparisons).
    #[serde(default)]
    pub force_tape: bool,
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
fn fifty() -> u64 {
    50
}
fn one() -> f32 {
    1.0
}
fn default_eps() -> f32 {
    1e-5
}
fn default_init() -> Init {
    Init::Default
}
fn default_mesh_resolution() -> usize {
    128
}
fn relu() -> Activation {
    Activation::Relu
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
        }
    }
}

impl PointsConfig {
    /// Checks every range, naming the key of the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, expected: String| Err(Error::Config { key: key.into(), expected });
        let t = &self.training;
        let [w, h] = self.data.image_size;
        if w == 0 || h == 0 {
            return bad("data.image_size", format!("two integers > 0, got [{w}, {h}]"));
        }
        if self.data.train_stride == 0 {
            return bad("data.train_stride", "an integer >= 1".into());
        }
        if self.renderer.kind != "sphere_tracing" {
            return bad("renderer.type", format!("sphere_tracing, got {}", self.renderer.kind));
        }
        if self.implicit_function.kind != "neural_surface" {
            return bad("implicit_function.type", format!("neural_surface, got {}", self.implicit_function.kind));
        }
        if t.batch_size == 0 {
            return bad("training.batch_size", "an integer >= 1".into());
        }
        if !(t.lr.is_finite() && t.lr > 0.0) {
            return bad("training.lr", format!("a finite number > 0, got {}", t.lr));
        }
        if !(t.lr_scheduler_gamma.is_finite() && t.lr_scheduler_gamma > 0.0) || t.lr_scheduler_step_size == 0 {
            return bad("training.lr_scheduler_gamma", "gamma > 0 and step_size >= 1".into());
        }
        for (key, v) in
            [("inter_weight", t.inter_weight), ("eikonal_weight", t.eikonal_weight), ("normal_weight", t.normal_weight)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return bad(&format!("training.{key}"), format!("a finite number >= 0, got {v}"));
            }
        }
        let [lo, hi] = t.bounds;
        if !(0..3).all(|j| lo[j].is_finite() && hi[j].is_finite() && lo[j] < hi[j]) {
            return bad(
                "training.bounds",
                format!("[[x0, y0, z0], [x1, y1, z1]] with each min < max, got {:?}", t.bounds),
            );
        }
        if t.mesh_resolution < 2 {
            return bad("training.mesh_resolution", format!("an integer >= 2, got {}", t.mesh_resolution));
        }
        if let Some(s) = t.max_seconds
            && !(s.is_finite() && s > 0.0)
        {
            return bad("training.max_seconds", format!("a number of seconds > 0, got {s}"));
        }
        if let Some(s) = t.eval_at_seconds.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
            return bad("training.eval_at_seconds", format!("seconds >= 0, got {s}"));
        }
        self.implicit_function.network().validate("implicit_function")
    }

    /// The data folder: `data.data_dir`, else `$NSR_DATA`, else `../shared/data`.
    pub fn data_dir(&self) -> PathBuf {
        if !self.data.data_dir.as_os_str().is_empty() {
            return self.data.data_dir.clone();
        }
        std::env::var_os("NSR_DATA").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("../shared/data"))
    }

    /// The cloud file.
    pub fn cloud_path(&self) -> PathBuf {
        self.data_dir().join(&self.data.point_cloud_path)
    }
}
