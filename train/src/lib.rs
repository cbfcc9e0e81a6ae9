//! Neural SDF training: point clouds and posed images in, checkpoints, meshes and measured accuracy out.
//!
//! So far: [`data`] (point clouds from npz, ply and xyz, validated), [`eval`] (Chamfer distance with an exact
//! k-d tree, PSNR) and [`checkpoint`] (safetensors weights plus a JSON sidecar, written atomically).
#![warn(missing_docs)]

pub mod checkpoint;
pub mod data;
pub mod eval;
