//! Neural SDF training: point clouds and posed images in, checkpoints, meshes and measured accuracy out.
//!
//! [`model`] (harmonic encoding, distance network, the network as an [`nsr_sdf::Sdf`]), [`data`] (point clouds
//! from npz, ply and xyz, validated), [`eval`] (Chamfer distance with an exact k-d tree, PSNR) and [`checkpoint`]
//! (safetensors weights plus a JSON sidecar, written atomically).
#![warn(missing_docs)]

pub mod checkpoint;
pub mod config;
pub mod data;
pub mod driver;
mod error;
pub mod eval;
pub mod model;
pub mod points;
mod progress;

pub use progress::Progress;

pub use error::{Error, Result};

/// The generator of a training run: PCG-32, whose 64-bit state and stream serialise to JSON exactly (Pcg64's u128
/// do not), so a checkpoint resumes the same random stream.
pub type RunRng = rand_pcg::Pcg32;
