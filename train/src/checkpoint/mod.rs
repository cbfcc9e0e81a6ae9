//! Crash-safe training checkpoints: safetensors weights and optimiser tensors plus a JSON
//! sidecar (config, epoch, optimiser scalars, RNG state) that commits them.
//!
//! A checkpoint directory holds `checkpoint.json` and the two `.safetensors` files it names with
//! their lengths and checksums. [`save_checkpoint`] writes tensor files first and the sidecar
//! last, each by temp-file + fsync + rename, so a run killed at any moment (SIGKILL included)
//! leaves the previous complete checkpoint or the new one; [`load_checkpoint`] verifies both.
//!
//! ```
//! use nsr_train::checkpoint::{Checkpoint, TensorMap, load_checkpoint, save_checkpoint};
//! let dir = std::env::temp_dir().join(format!("nsr-ckpt-doc-{}", std::process::id()));
//! let mut weights = TensorMap::new();
//! weights.insert("layer.0.bias".into(), (vec![2], vec![0.5, -1.0]));
//! let ckpt = Checkpoint {
//!     epoch: 3, config: serde_json::json!({"seed": 1}), weights, optimizer: TensorMap::new(),
//!     optimizer_state: serde_json::json!({"step": 3}), rng: serde_json::json!([1, 2]),
//! };
//! save_checkpoint(&dir, &ckpt).unwrap();
//! assert_eq!(load_checkpoint(&dir).unwrap(), ckpt);
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod atomic;
mod error;
mod store;
mod tensors;

pub use error::{CheckpointError, Result};
pub use store::{Checkpoint, SIDECAR, has_checkpoint, load_checkpoint, save_checkpoint};
pub use tensors::TensorMap;
