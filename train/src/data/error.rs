use std::path::{Path, PathBuf};

/// A point-cloud file that could not be used, and why: displays as one line, `path: problem`.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct DataError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub kind: DataErrorKind,
}

/// What is wrong with a point-cloud file.
#[derive(Debug, thiserror::Error)]
pub enum DataErrorKind {
    /// The file could not be opened or read.
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// The extension names no format this reader knows.
    #[error("unknown point-cloud format (expected .npz, .npy, .ply or .xyz)")]
    UnknownFormat,
    /// The archive has no array under the requested key.
    #[error("no array '{key}' (the archive holds: {available})")]
    MissingKey {
        /// The key asked for.
        key: String,
        /// The keys present, comma-separated.
        available: String,
    },
    /// The file ends before the data its header promises.
    #[error("truncated: {0}")]
    Truncated(String),
    /// The element type is not a float the reader accepts.
    #[error("wrong dtype: {0}")]
    Dtype(String),
    /// The array does not have the (N, 3) shape of a point list.
    #[error("wrong shape: {0}")]
    Shape(String),
    /// The bytes do not follow the format.
    #[error("malformed: {0}")]
    Malformed(String),
    /// No points.
    #[error("the point cloud is empty")]
    Empty,
    /// A point or normal with a NaN or infinite coordinate.
    #[error("{what} {index} is not finite: ({x}, {y}, {z})")]
    NonFinite {
        /// "point" or "normal".
        what: &'static str,
        /// Its index.
        index: usize,
        /// Coordinates as read.
        x: f32,
        /// y.
        y: f32,
        /// z.
        z: f32,
    },
    /// Normals are given but not one per point, or one has zero length.
    #[error("normals: {0}")]
    Normals(String),
}

impl DataErrorKind {
    /// Attach the file this happened in.
    pub fn at(self, path: &Path) -> DataError {
        DataError { path: path.to_path_buf(), kind: self }
    }
}

/// Result of loading point clouds.
pub type Result<T> = std::result::Result<T, DataError>;
