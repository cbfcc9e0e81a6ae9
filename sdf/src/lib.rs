//! Signed distance fields: analytic primitives, operations that combine them, and scenes of many
//! primitives behind a bounding-volume hierarchy.
//!
//! The central types are [`Sdf`] (any distance field, queried one point or a batch at a time),
//! [`Aabb`] (where a field's surface can be) and [`Points`] (a structure-of-arrays batch of query points).
//! Renderers see only [`Sdf`], so a trained network plugs in beside the analytic shapes.
//!
//! ```
//! use nsr_sdf::{Sdf, Vec3, primitives::Sphere};
//! let s = Sphere::new(Vec3::zeros(), 1.0);
//! assert!((s.distance(Vec3::new(2.0, 0.0, 0.0)) - 1.0).abs() < 1e-6);
//! ```
#![warn(missing_docs)]

mod aabb;
mod field;
mod points;
pub mod primitives;

pub use aabb::Aabb;
pub use field::Sdf;
pub use points::Points;

/// A point or direction in 3D, single precision (the renderers' working type).
pub type Vec3 = nalgebra::Vector3<f32>;
