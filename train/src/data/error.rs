use std::path::{Path, PathBuf};

/// A data file (point cloud, posed-dataset JSON or view image) that could not be used, and why: displays as one
/// line, `path: problem`.
#[derive(Debug, thiserror::Error)]
#[error("{}: {}", path.display(), escape_controls(&kind.to_string()))]
pub struct DataError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub kind: DataErrorKind,
}

/// What is wrong with a data file. The first group is about point clouds, the second about posed datasets
/// ([`crate::data::posed`]).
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
    /// A `transforms_*.json` that is not JSON, or not the NeRF-synthetic layout (a key of the wrong type).
    #[error("malformed JSON: {0}")]
    Json(String),
    /// A key the NeRF-synthetic format requires at the top level of a `transforms_*.json`.
    #[error("missing `{0}`")]
    MissingField(&'static str),
    /// `camera_angle_x` is not a usable horizontal field of view.
    #[error("camera_angle_x must be a finite angle in (0, pi) radians, got {0}")]
    CameraAngle(f64),
    /// The `frames` list is empty.
    #[error("`frames` is empty: a posed dataset needs at least one view")]
    NoFrames,
    /// One frame of a `transforms_*.json` lacks a key or has a pose that is no camera.
    #[error("frame {frame}: {problem}")]
    Frame {
        /// The frame's index in `frames`.
        frame: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// A view's image is neither at the path the frame gives nor at that path with `.png` appended.
    #[error("no such image (nor with .png appended), listed by frame {frame} of {}", json.display())]
    ImageNotFound {
        /// The frame's index in `frames`.
        frame: usize,
        /// The `transforms_*.json` listing it.
        json: PathBuf,
    },
    /// The image header claims more pixels than the file's bytes could encode (refused before decoding).
    #[error(
        "image header claims {width}x{height} pixels, more than a file of {file_len} bytes can hold: the header is \
         damaged or lies"
    )]
    ImageLargerThanFile {
        /// Width as claimed.
        width: u64,
        /// Height as claimed.
        height: u64,
        /// The file's length in bytes.
        file_len: u64,
    },
    /// The image file cannot be decoded.
    #[error("cannot decode image: {0}")]
    Image(String),
    /// The image header claims more pixels than a view may have (refused before decoding).
    #[error("image header claims {width}x{height} pixels, over the limit of {limit} pixels per view")]
    ImageTooLarge {
        /// Width as claimed.
        width: u64,
        /// Height as claimed.
        height: u64,
        /// The most pixels a view may have.
        limit: u64,
    },
    /// A view's image differs in size from the dataset's first one.
    #[error("image is {width}x{height}, but {} is {first_width}x{first_height}: all views must share a size", first.display())]
    ImageSize {
        /// This image's width.
        width: u32,
        /// This image's height.
        height: u32,
        /// The first view's image.
        first: PathBuf,
        /// Its width.
        first_width: u32,
        /// Its height.
        first_height: u32,
    },
    /// A loading option out of its range for this dataset.
    #[error("option `{name}`: {problem}")]
    Option {
        /// The option (`num_views`, `holdout_every`, `image_size`, `split`).
        name: &'static str,
        /// What was given and what was expected.
        problem: String,
    },
}

impl DataErrorKind {
    /// Attach the file this happened in.
    pub fn at(self, path: &Path) -> DataError {
        DataError { path: path.to_path_buf(), kind: self }
    }
}

/// Result of loading point clouds.
pub type Result<T> = std::result::Result<T, DataError>;

/// `text` with control characters (a newline in a key read from a file, say) written as escapes, so that an error
/// quoting a hostile file stays one line.
pub fn escape_controls(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}
