//! The neural surface model: the input encoding, the distance network, and its frozen form as an [`nsr_sdf::Sdf`]
//! (traced through `nsr_render::accel`'s empty-space skipping).

mod encoding;
mod field;
mod mlp;
mod network;
mod sincos;

pub use encoding::Harmonic;
pub use field::NeuralSdf;
pub use mlp::{Activation, Init, Mlp, bias_name, weight_name};
pub use network::{NetworkConfig, SdfNetwork, forward_var};
