use std::path::PathBuf;

/// Why training, meshing or evaluation could not go on. Each prints as one line naming the file or config key.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A config value out of range.
    #[error("key `{key}`: expected {expected}")]
    Config {
        /// The dotted config key.
        key: String,
        /// What was expected (and what was given).
        expected: String,
    },
    /// A point cloud or posed dataset could not be read.
    #[error(transparent)]
    Data(#[from] crate::data::DataError),
    /// A checkpoint could not be written or read.
    #[error(transparent)]
    Checkpoint(#[from] crate::checkpoint::CheckpointError),
    /// A checkpoint does not fit the network it is loaded into.
    #[error("{}: {problem}", path.display())]
    Incompatible {
        /// The checkpoint.
        path: PathBuf,
        /// What does not fit.
        problem: String,
    },
    /// Training diverged: a loss term, gradient or parameter became NaN or infinite.
    #[error("training diverged at {step}: {problem}; {kept}")]
    Diverged {
        /// Which step (`step 37`, `pretraining step 5`).
        step: String,
        /// What became non-finite.
        problem: String,
        /// What was kept on disk, and what to do.
        kept: String,
    },
    /// A checkpoint could not be written (a full disk, a folder that cannot be made); the one before it, if any,
    /// is untouched.
    #[error("checkpoint not saved: {source}; {kept}")]
    Save {
        /// What failed, naming the file.
        source: crate::checkpoint::CheckpointError,
        /// What was kept on disk, and what to do.
        kept: String,
    },
    /// Rendering or meshing failed.
    #[error(transparent)]
    Render(#[from] nsr_render::Error),
    /// Meshing or writing a mesh failed.
    #[error(transparent)]
    Mesh(#[from] nsr_render::mesh::MeshError),
    /// Evaluation failed.
    #[error(transparent)]
    Eval(#[from] crate::eval::EvalError),
    /// A result file could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
