//! Sidecar version 1, as the `points` trainer wrote it before the state was typed: optimiser scalars and the RNG
//! as free-form JSON, the pretraining flag inside the run's config. Read and converted, field by field, with an
//! error naming the field where one is missing; a version-1 checkpoint without optimiser state (a weights-only
//! export, `"optimizer_state": {}` and `"rng": null`) loads as weights only.

use super::state::AdamState;
use super::store::FileRef;
use super::{Checkpoint, CheckpointError, Result, TensorMap, TrainingState};
use crate::RunRng;
use serde::Deserialize;
use serde_json::Value;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SidecarV1 {
    #[allow(dead_code)]
    format: String,
    #[allow(dead_code)]
    version: u32,
    epoch: u64,
    weights: FileRef,
    optimizer: FileRef,
    optimizer_state: Value,
    rng: Value,
    config: Value,
}

/// Version 1's optimiser scalars (its Adam always ran with the defaults, which it did not store).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OptimizerV1 {
    adam_steps: u32,
    lr: f32,
    steps_total: u64,
}

/// Reads a version-1 sidecar (`text`), its tensor files through `read`.
pub(super) fn load_v1(
    text: &[u8],
    read: impl Fn(&FileRef) -> Result<TensorMap>,
    bad: &dyn Fn(String) -> CheckpointError,
) -> Result<Checkpoint> {
    let s: SidecarV1 = serde_json::from_slice(text).map_err(|e| bad(e.to_string()))?;
    let mut task = s.config;
    let pretrained = task.as_object_mut().and_then(|c| c.remove("pretrained"));
    let weights_only = s.optimizer_state.as_object().is_some_and(|o| o.is_empty()) && s.rng.is_null();
    let training = if weights_only {
        None
    } else {
        let v1 = |what: &str, e: String| bad(format!("version 1 {what}: {e} (resave with a newer run to convert)"));
        let o: OptimizerV1 =
            serde_json::from_value(s.optimizer_state).map_err(|e| v1("optimizer_state", e.to_string()))?;
        let rng: RunRng = serde_json::from_value(s.rng).map_err(|e| v1("rng", e.to_string()))?;
        let pretrained =
            pretrained.and_then(|p| p.as_bool()).ok_or_else(|| v1("config", "no boolean `pretrained`".into()))?;
        let adam = AdamState { steps: o.adam_steps, lr: o.lr, beta1: 0.9, beta2: 0.999, eps: 1e-8 };
        Some(TrainingState {
            epoch: s.epoch,
            steps: o.steps_total,
            pretrained,
            adam,
            moments: read(&s.optimizer)?,
            rng,
            curve: Vec::new(),
            health: Default::default(),
            in_epoch: None,
            clock: Default::default(),
        })
    };
    Ok(Checkpoint { task, weights: read(&s.weights)?, training })
}
