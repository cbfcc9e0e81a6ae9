//! Errors of the autodiff crate.

/// What can go wrong outside the hot loops (which assert shapes instead).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// `grad` was asked to differentiate an output that is not a 1x1 scalar without a seed.
    #[error("output {index} has shape {shape:?}; grad needs 1x1 outputs or explicit seeds")]
    NonScalarOutput {
        /// Position of the output in the list.
        index: usize,
        /// Its shape.
        shape: (usize, usize),
    },
    /// A seed's shape differs from its output's.
    #[error("seed {index} has shape {seed:?} but its output has shape {output:?}")]
    SeedShape {
        /// Position of the seed.
        index: usize,
        /// The seed's shape.
        seed: (usize, usize),
        /// The output's shape.
        output: (usize, usize),
    },
    /// Outputs and seeds differ in number.
    #[error("{outputs} outputs but {seeds} seeds")]
    SeedCount {
        /// Number of outputs.
        outputs: usize,
        /// Number of seeds.
        seeds: usize,
    },
    /// Variables from two different tapes were mixed in one `grad` call.
    #[error("variables from different tapes were passed to grad")]
    ForeignTape,
    /// A parameter name was not found in a [`crate::ParamSet`].
    #[error("no parameter named {0:?}")]
    UnknownParam(String),
    /// A parameter name was registered twice.
    #[error("parameter {0:?} registered twice")]
    DuplicateParam(String),
    /// A value loaded into a parameter has the wrong shape.
    #[error("parameter {name:?} has shape {expected:?}, got {got:?}")]
    ParamShape {
        /// The parameter.
        name: String,
        /// Its shape.
        expected: (usize, usize),
        /// The shape offered.
        got: (usize, usize),
    },
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, Error>;
