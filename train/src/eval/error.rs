/// Why an evaluation metric could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A metric was asked of an empty point set or image.
    #[error("{0} is empty")]
    Empty(&'static str),
    /// Inputs that must pair up differ in length.
    #[error("{what}: lengths differ ({a} and {b})")]
    Length {
        /// What was being compared.
        what: &'static str,
        /// First length.
        a: usize,
        /// Second length.
        b: usize,
    },
    /// A NaN or infinite input value.
    #[error("{what} has a non-finite value at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Where.
        index: usize,
    },
    /// An image smaller than a metric's window.
    #[error("ssim needs images of at least {window}x{window} pixels (its window), got {width}x{height}")]
    TooSmall {
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The window's side.
        window: usize,
    },
    /// Sampling the mesh failed (e.g. it has no area).
    #[error(transparent)]
    Mesh(#[from] nsr_render::mesh::MeshError),
}

/// Result of evaluation.
pub type Result<T> = std::result::Result<T, EvalError>;
