//! The neural surface model: the input encoding, the distance network, and its frozen form as an [`nsr_sdf::Sdf`].

mod encoding;
mod field;
mod network;

pub use encoding::Harmonic;
pub use field::NeuralSdf;
pub use network::{Activation, Init, NetworkConfig, SdfNetwork, bias_name, forward_var, weight_name};
