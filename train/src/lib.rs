//! Neural SDF training: point clouds and posed images in, checkpoints, meshes and measured accuracy out.
//!
//! [`model`] (harmonic encoding, distance network, the network as an [`nsr_sdf::Sdf`]), [`data`] (point clouds
//! from npz, ply and xyz, validated), [`eval`] (Chamfer distance with an exact k-d tree, PSNR) and [`checkpoint`]
//! (safetensors weights plus a JSON sidecar, written atomically).
#![warn(missing_docs)]

pub mod checkpoint;
pub mod data;
mod error;
pub mod eval;
pub mod model;
pub mod points;
mod progress;

pub use progress::Progress;

pub use error::{Error, Result};
