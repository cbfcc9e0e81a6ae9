//! The networks: the harmonic encoding, a generic [`Mlp`], the distance network of the points fit and its frozen
//! form as an [`nsr_sdf::Sdf`] (traced through `nsr_render::accel`'s empty-space skipping), and the trunk and
//! colour head of image training ([`RadianceNetwork`]).

mod encoding;
mod field;
mod hash_grid;
mod mlp;
mod network;
mod point_encoding;
mod radiance;
mod sincos;

pub use encoding::Harmonic;
pub use field::NeuralSdf;
pub use hash_grid::HashGrid;
pub use mlp::{Activation, Init, Mlp, bias_name, weight_name};
pub use network::{NetworkConfig, SdfNetwork, forward_var};
pub use point_encoding::{PointEncoding, TABLE_NAME};
pub use radiance::{COLOUR_PREFIX, RadianceConfig, RadianceLayout, RadianceNetwork, RadianceOutput};
