//! The config parts every training task shares: the `training` section and where data is found.

use crate::model::Init;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `training` section every task shares (the course's keys and the toolkit's additions), with one set of
/// defaults and one validation.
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
    /// The rate rises linearly from `lr / lr_warmup_steps` to the schedule's over the first this many steps (the
    /// warm-up of instant-NGP's and NeuS's recipes; 0 = none).
    #[serde(default)]
    pub lr_warmup_steps: u64,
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
    /// Also write a checkpoint every this many steps, part way through an epoch too (a long epoch then loses at
    /// most this many steps to a kill); absent, only `checkpoint_interval`'s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every_steps: Option<u64>,
    /// Where checkpoints go; empty means `<out>/checkpoints/<task>`.
    #[serde(default)]
    pub checkpoint_dir: PathBuf,
    /// Continue from the checkpoint in `checkpoint_dir`, if there is one.
    #[serde(default)]
    pub resume: bool,
    /// End training after this many seconds of wall time (then checkpoint, mesh and render as at the end).
    #[serde(default)]
    pub max_seconds: Option<f64>,
    /// End training once this many steps (pretraining excluded, resumed ones included) are taken: a budget that
    /// does not depend on how busy the machine is (`nsr study --budget 400steps`); absent, none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
    /// Training seconds (evaluations excluded) at which to mesh and measure the Chamfer distance against the
    /// held-out points (SPEC W3: 30, 60, 120, 240, 480); the results go to the summary's `timeline`.
    #[serde(default)]
    pub eval_at_seconds: Vec<f64>,
    /// Also measure every this many steps (quality against steps rather than time); absent, never.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_every_steps: Option<u64>,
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
    /// Warn (stderr and the summary's `warnings`) when the eikonal term or the gradient norm is this many times its
    /// median over the last `health_window` steps: a spike is worth a line, not the end of the run.
    #[serde(default = "hundred")]
    pub health_factor: f32,
    /// Steps in that median's window; nothing is judged before the window is full (the start of training).
    #[serde(default = "fifty")]
    pub health_window: u64,
}

fn fifty() -> u64 {
    50
}
fn one() -> f32 {
    1.0
}
fn hundred() -> f32 {
    100.0
}
fn default_init() -> Init {
    Init::Default
}
fn default_mesh_resolution() -> usize {
    128
}

impl TrainingConfig {
    /// Checks every range, naming the key of the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, expected: String| Err(Error::Config { key: format!("training.{key}"), expected });
        if self.batch_size == 0 {
            return bad("batch_size", "an integer >= 1".into());
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad("lr", format!("a finite number > 0, got {}", self.lr));
        }
        if !(self.lr_scheduler_gamma.is_finite() && self.lr_scheduler_gamma > 0.0) || self.lr_scheduler_step_size == 0 {
            return bad("lr_scheduler_gamma", "gamma > 0 and step_size >= 1".into());
        }
        for (key, v) in [
            ("inter_weight", self.inter_weight),
            ("eikonal_weight", self.eikonal_weight),
            ("normal_weight", self.normal_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, format!("a finite number >= 0, got {v}"));
            }
        }
        let [lo, hi] = self.bounds;
        if !(0..3).all(|j| lo[j].is_finite() && hi[j].is_finite() && lo[j] < hi[j]) {
            return bad("bounds", format!("[[x0, y0, z0], [x1, y1, z1]] with each min < max, got {:?}", self.bounds));
        }
        if self.mesh_resolution < 2 {
            return bad("mesh_resolution", format!("an integer >= 2, got {}", self.mesh_resolution));
        }
        if let Some(s) = self.max_seconds
            && !(s.is_finite() && s > 0.0)
        {
            return bad("max_seconds", format!("a number of seconds > 0, got {s}"));
        }
        if let Some(s) = self.eval_at_seconds.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
            return bad("eval_at_seconds", format!("seconds >= 0, got {s}"));
        }
        if !(self.health_factor.is_finite() && self.health_factor > 1.0) {
            return bad("health_factor", format!("a finite number > 1, got {}", self.health_factor));
        }
        if self.health_window == 0 {
            return bad("health_window", "an integer >= 1".into());
        }
        if self.max_steps == Some(0) {
            return bad("max_steps", "an integer >= 1".into());
        }
        if self.checkpoint_every_steps == Some(0) {
            return bad("checkpoint_every_steps", "an integer >= 1".into());
        }
        if self.eval_every_steps == Some(0) {
            return bad("eval_every_steps", "an integer >= 1".into());
        }
        Ok(())
    }

    /// The learning rate of epoch `epoch`: `lr * gamma^(epoch / step_size)`.
    pub fn lr_at(&self, epoch: u64) -> f32 {
        self.lr * self.lr_scheduler_gamma.powf(epoch as f32 / self.lr_scheduler_step_size as f32)
    }

    /// The learning rate of the step after `steps` steps in epoch `epoch`: [`TrainingConfig::lr_at`] times the
    /// warm-up's ramp.
    pub fn lr_at_step(&self, epoch: u64, steps: u64) -> f32 {
        let ramp =
            if self.lr_warmup_steps == 0 { 1.0 } else { ((steps + 1) as f32 / self.lr_warmup_steps as f32).min(1.0) };
        self.lr_at(epoch) * ramp
    }

    /// The checkpoint folder of a run of `task` writing to `out`.
    pub fn checkpoint_dir(&self, out: &Path, task: &str) -> PathBuf {
        if self.checkpoint_dir.as_os_str().is_empty() {
            out.join("checkpoints").join(task)
        } else {
            self.checkpoint_dir.clone()
        }
    }
}

/// The data folder: `configured` (a config's `data.data_dir`) unless empty, else `$NSR_DATA`, else
/// `../shared/data`.
pub fn data_dir(configured: &Path) -> PathBuf {
    if !configured.as_os_str().is_empty() {
        return configured.to_path_buf();
    }
    std::env::var_os("NSR_DATA").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("../shared/data"))
}
