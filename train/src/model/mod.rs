//! The neural surface model: the input encoding, the distance network, and its frozen form as an [`nsr_sdf::Sdf`],
//! with empty-space skipping for tracing it.

mod encoding;
mod field;
mod network;
mod occupancy;
mod sincos;
mod skipping;

pub use encoding::Harmonic;
pub use field::NeuralSdf;
pub use network::{Activation, Init, NetworkConfig, SdfNetwork, bias_name, forward_var, relu_mlp, weight_name};
pub use occupancy::{GridSettings, OccupancyGrid};
pub use skipping::SkippingSdf;
