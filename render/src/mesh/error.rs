use std::path::PathBuf;

/// Why a mesh could not be extracted, built or written.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The grid needs at least two samples per axis to hold one cell.
    #[error("marching cubes: resolution {0} is too small (need at least 2 samples per axis)")]
    Resolution(usize),
    /// The grid would hold more vertices than a 32-bit index (or a PLY `int`) can name.
    #[error("marching cubes: resolution {0} is too large for 32-bit vertex indices")]
    TooLarge(usize),
    /// Bounds must be finite with `min < max` on every axis.
    #[error("marching cubes: bounds {min:?}..{max:?} are empty or not finite")]
    Bounds {
        /// Lowest corner given.
        min: [f32; 3],
        /// Highest corner given.
        max: [f32; 3],
    },
    /// The field returned NaN or an infinity, so no surface position can be interpolated there.
    #[error("marching cubes: the distance field returned {value} at ({x}, {y}, {z})")]
    NonFinite {
        /// The offending value.
        value: f32,
        /// Grid point x.
        x: f32,
        /// Grid point y.
        y: f32,
        /// Grid point z.
        z: f32,
    },
    /// A triangle names a vertex that does not exist, or the normal count differs from the vertex count.
    #[error("mesh: {0}")]
    Invalid(String),
    /// Surface sampling needs a mesh with positive area.
    #[error("mesh: cannot sample a surface of zero area ({triangles} triangles)")]
    ZeroArea {
        /// Number of triangles in the mesh.
        triangles: usize,
    },
    /// Writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Result of mesh operations.
pub type Result<T> = std::result::Result<T, MeshError>;
