//! What a checkpoint holds besides the weights, as typed structures: where training stands, the optimiser's state
//! and the random generator's. Every structure refuses unknown fields, so a sidecar written by another version
//! fails with the field's name instead of resuming with silent defaults.

use super::TensorMap;
use crate::RunRng;
use crate::driver::Health;
use serde::{Deserialize, Serialize};

/// Everything a run needs to continue exactly where it stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingState {
    /// Epochs completed.
    pub epoch: u64,
    /// Optimisation steps taken (pretraining excluded).
    pub steps: u64,
    /// Whether pretraining has finished.
    pub pretrained: bool,
    /// The optimiser.
    pub adam: AdamState,
    /// Adam's moment estimates by name: `m.<param>` and `v.<param>` (none before its first step).
    pub moments: TensorMap,
    /// The run's generator, as it stood.
    pub rng: RunRng,
    /// The mean total loss of every epoch so far (the summary's `curve`), so a resumed run reports the whole curve.
    pub curve: Vec<f32>,
    /// The spike monitor's windows and warnings, so a resumed run warns where an uninterrupted one would.
    pub health: Health,
    /// The epoch `training.max_seconds` interrupted (`epoch` counts the completed ones only), so a resumed run
    /// finishes it with the same batches instead of starting the next.
    pub in_epoch: Option<PartialEpoch>,
    /// The training clock and the timeline, so a resumed run counts `training.max_seconds` and
    /// `training.eval_at_seconds` on from where it stopped and reports the whole timeline.
    pub clock: ClockState,
}

/// Where a run's training clock and its timeline stood.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClockState {
    /// Training seconds at the last step (evaluations excluded).
    pub seconds: f64,
    /// The summary's timeline so far, one JSON object a measurement.
    pub timeline: Vec<serde_json::Value>,
    /// The sum of the total losses since the last measurement, and their count (the next one's mean loss).
    pub loss_sum: f64,
    /// See `loss_sum`.
    pub loss_steps: u32,
}

/// What is left of an epoch stopped part way.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartialEpoch {
    /// Steps of the epoch still to take.
    pub steps_left: usize,
    /// The task's record of them (its remaining batches; null for a task whose epoch is only a count).
    pub task: serde_json::Value,
    /// The sum of the epoch's total losses so far, and their count (its entry of the curve goes on from them).
    pub loss_sum: f64,
    /// See `loss_sum`.
    pub loss_steps: u32,
}

/// Adam's scalars (its moments are tensors, stored beside the weights).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdamState {
    /// Steps taken (the bias correction's `t`).
    pub steps: u32,
    /// Learning rate at the time of the save (the schedule's position is the epoch).
    pub lr: f32,
    /// First-moment decay.
    pub beta1: f32,
    /// Second-moment decay.
    pub beta2: f32,
    /// Denominator guard.
    pub eps: f32,
}

/// The sidecar's record of a [`TrainingState`] (its moments are a tensor file).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TrainingRecord {
    pub epoch: u64,
    pub steps: u64,
    pub pretrained: bool,
    pub adam: AdamState,
    pub moments: super::store::FileRef,
    pub rng: RunRng,
    /// Absent in sidecars written before the curve was kept: an empty curve.
    #[serde(default)]
    pub curve: Vec<f32>,
    /// Absent in sidecars written before the monitor: empty windows (a fresh warm-up).
    #[serde(default)]
    pub health: Health,
    /// Absent when the last epoch was complete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub in_epoch: Option<PartialEpoch>,
    /// Absent in sidecars written before the clock was kept: a clock at zero and no timeline (such a run counts
    /// its time from the resume, as it used to).
    #[serde(default)]
    pub clock: ClockState,
}
