//! Neural SDF training: data in, checkpoints, meshes and measured accuracy out.
//!
//! [`driver`] runs every training task (the clock, progress, checkpoints and resume, divergence detection, the
//! summary); [`points`] is the point-cloud fit it runs. [`model`] holds the harmonic encoding, a generic
//! [`model::Mlp`], the distance network and its frozen form as an [`nsr_sdf::Sdf`]; [`data`] reads point clouds
//! (npz, ply, xyz) and posed images (NeRF-synthetic folders), validated; [`eval`] measures (Chamfer distance
//! with an exact k-d tree, PSNR, SSIM); [`checkpoint`] stores typed state (safetensors plus a JSON sidecar, written
//! atomically); [`config`] holds the sections every task shares.
#![warn(missing_docs)]

pub mod checkpoint;
pub mod config;
pub mod data;
pub mod driver;
mod error;
pub mod eval;
pub mod images;
pub mod model;
pub mod points;
mod progress;

pub use progress::Progress;

pub use error::{Error, Result};

/// The generator of a training run: PCG-32, whose 64-bit state and stream serialise to JSON exactly (Pcg64's u128
/// do not), so a checkpoint resumes the same random stream.
pub type RunRng = rand_pcg::Pcg32;
