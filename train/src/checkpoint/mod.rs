//! Crash-safe training checkpoints: safetensors weights and optimiser moments plus a JSON sidecar that commits
//! them, with every piece of state typed.
//!
//! A checkpoint directory holds `checkpoint.json` and the `.safetensors` files it names with their lengths and
//! checksums. [`save_checkpoint`] writes tensor files first and the sidecar last, each by temp-file + fsync +
//! rename, so a run killed at any moment (SIGKILL included) leaves the previous complete checkpoint or the new
//! one; [`load_checkpoint`] verifies them all. A [`Checkpoint`] holds the task's own description of the run (its
//! config, read back by the task), the weights, and, unless it is a weights-only export, a [`TrainingState`]:
//! epoch, step count, Adam's scalars and moments, the generator. [`param_tensors`], [`load_params`],
//! [`adam_state`] and [`restore_adam`] turn parameters and the optimiser into tensors and back, for every task.
//!
//! ```
//! use nsr_train::checkpoint::{Checkpoint, TensorMap, load_checkpoint, save_checkpoint};
//! let dir = std::env::temp_dir().join(format!("nsr-ckpt-doc-{}", std::process::id()));
//! let mut weights = TensorMap::new();
//! weights.insert("layers.0.bias".into(), (vec![1, 2], vec![0.5, -1.0]));
//! let ckpt = Checkpoint { task: serde_json::json!({"seed": 1}), weights, training: None };
//! save_checkpoint(&dir, &ckpt).unwrap();
//! assert_eq!(load_checkpoint(&dir).unwrap(), ckpt);
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod atomic;
mod error;
mod legacy;
mod params;
mod state;
mod store;
mod tensors;

pub use error::{CheckpointError, Result};
pub use params::{adam_state, load_params, param_tensors, restore_adam};
pub use state::{AdamState, ClockState, PartialEpoch, TrainingState};
pub use store::{Checkpoint, SIDECAR, has_checkpoint, load_checkpoint, save_checkpoint};
pub use tensors::TensorMap;
