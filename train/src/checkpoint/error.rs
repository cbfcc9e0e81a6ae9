use std::path::PathBuf;

use crate::data::escape_controls;

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file operation failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The sidecar is not a checkpoint description this version reads.
    #[error("{}: bad checkpoint sidecar: {}", path.display(), escape_controls(problem))]
    Sidecar {
        /// The sidecar file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A tensor file does not match what the sidecar recorded, or is not valid safetensors.
    #[error("{}: bad tensor file: {}", path.display(), escape_controls(problem))]
    Tensors {
        /// The tensor file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The checkpoint does not fit what it is loaded into (a missing or misshapen parameter or moment).
    #[error("{}: {}", path.display(), escape_controls(problem))]
    Mismatch {
        /// The checkpoint.
        path: PathBuf,
        /// What does not fit.
        problem: String,
    },
    /// A tensor handed to `save` is inconsistent (shape against data) or holds NaN/Inf.
    #[error("tensor '{name}': {problem}")]
    BadTensor {
        /// Tensor name.
        name: String,
        /// What is wrong.
        problem: String,
    },
}

/// Result of checkpoint operations.
pub type Result<T> = std::result::Result<T, CheckpointError>;
