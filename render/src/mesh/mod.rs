//! Triangle meshes from distance fields: marching cubes, mesh measures and sampling, PLY files.
//!
//! [`MarchingCubes`] samples any [`nsr_sdf::Sdf`] on a grid and returns a [`Mesh`] (shared
//! vertices, field normals, outward winding); [`write_ply`] / [`save_ply`] store it for MeshLab or
//! Blender; [`Mesh::sample_surface`] draws area-weighted points for the Chamfer distance.
//!
//! ```
//! use nsr_render::mesh::MarchingCubes;
//! use nsr_sdf::{Aabb, Vec3, primitives::Sphere};
//! let bounds = Aabb::new(Vec3::repeat(-1.5), Vec3::repeat(1.5));
//! let mesh = MarchingCubes::new(24, bounds).extract(&Sphere::new(Vec3::zeros(), 1.0)).unwrap();
//! assert!(mesh.topology().is_watertight());
//! assert_eq!(mesh.euler_characteristic(), 2);
//! ```

mod error;
mod extract;
#[allow(clippy::module_inception)]
mod mesh;
mod ply;
mod tables;
mod topology;

pub use error::{MeshError, Result};
pub use extract::MarchingCubes;
pub use mesh::Mesh;
pub use ply::{PlyFormat, save_ply, write_ply};
pub use topology::Topology;

#[cfg(test)]
mod tests;
