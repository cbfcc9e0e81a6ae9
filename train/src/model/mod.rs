//! The neural surface model: the input encoding, the distance network, and its frozen form as an [`nsr_sdf::Sdf`]
//! (traced through `nsr_render::accel`'s empty-space skipping).

mod encoding;
mod field;
mod network;
mod sincos;

pub use encoding::Harmonic;
pub use field::NeuralSdf;
pub use network::{Activation, Init, NetworkConfig, SdfNetwork, bias_name, forward_var, relu_mlp, weight_name};
