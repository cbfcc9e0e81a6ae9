/// Errors of the render crate: impossible cameras and settings, and image files that cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A camera that cannot form an image (eye on the target, up along the view, zero size, ...).
    #[error("degenerate camera: {0}")]
    Camera(String),
    /// A tracer setting out of its range.
    #[error("invalid setting `{key}`: {expected}")]
    Setting {
        /// The setting's name as in the config (`renderer.max_iters`).
        key: &'static str,
        /// What was expected instead.
        expected: String,
    },
    /// Writing a PNG or GIF failed.
    #[error("cannot write {path}: {source}")]
    Image {
        /// The file being written.
        path: String,
        /// Why.
        source: image::ImageError,
    },
    /// Any other I/O failure (creating the output folder).
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// Result with the render crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
